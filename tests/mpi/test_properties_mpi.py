"""The property-based input test at 2 and 3 ranks: random changes to a valid case (a fixed seed,
the same on every rank) end, on every rank, with the same exit status: 0, 2 (refused with a
message) or 3 (stopped saying why); never a hang or a traceback."""
import random

import pytest
from mpi4py import MPI

from parsw.cli import run_case
from tests.unit.test_properties import BASE, KEYS, _toml

pytestmark = pytest.mark.mpi(min_size=2)

POOL = [-1, 0, 1, 3, 10**12, -1.5, 0.0, 1e-9, 0.5, 2.5, 1e9, float("inf"), float("nan"), True, "",
        "x", "wall", "periodic", "vila", "../../evil", "a,b", [], [1.0], [0.0, 0.0], [1.0, 2.0],
        [2.0, 1.0], {"type": "cone"}]


def test_random_cases_end_the_same_on_every_rank(tmp_path_factory):
    comm = MPI.COMM_WORLD
    d = comm.bcast(str(tmp_path_factory.mktemp("prop")) if comm.rank == 0 else None)
    rng = random.Random(12345)
    for k in range(25):
        raw = {s: dict(t) for s, t in BASE.items()}
        for _ in range(rng.randint(1, 3)):
            section, key = rng.choice(KEYS)
            raw.setdefault(section, {})[key] = rng.choice(POOL)
        path = f"{d}/case{k}.toml"
        if comm.rank == 0:
            with open(path, "w") as f:
                f.write(_toml(raw))
        comm.Barrier()
        code = run_case(path, f"{d}/out{k}", comm, quiet=True)
        codes = comm.allgather(code)
        assert len(set(codes)) == 1 and codes[0] in (0, 2, 3), (k, raw, codes)
