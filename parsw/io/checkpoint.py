"""Checkpoints: everything a run needs to go on exactly where it stopped.

A checkpoint is one HDF5 file written by all ranks (io/parallel_h5.py), whole or not at all:
  /fields/<name>   every particle field (particles.FIELDS) at full precision, rank blocks in rank order
  /stage/ax, ay    the accelerations of the current state (the next step's first RK4 stage)
  /stage/grad      the velocity gradient (elliptic kernel only)
  /stage/dlnh      d ln h / dt (the next depth solve's first guess)
  /ranks/counts    particles per rank; /ranks/edges the strip edges (along attrs axis: 0 x, 1 y)
  /output/...      the flood-map layers (each rank its own raster columns, (nx, ny) in all; its
                   rows, (ny, nx), for strips along y) and the gauge records so far
  attrs: time, step, case (the case file's text), n_ranks, format, schedule (JSON), water (JSON:
         the buffer sides' state, the next global id, the volume ledger), work_pending (1: the
         strips move by work after the next step), axis (the strips': a restart keeps it)
Every dataset carries the CRC-32 of each rank's block (io/parallel_h5.py). A restart refuses a
file whose data does not match them, or that breaks an invariant (a non-finite or non-positive
field where it must be positive, duplicate global ids, counts that do not add up), naming the
dataset.
Restarted at the same rank count, each rank takes back its own block in its own order, so the
run continues bit for bit. At another rank count each rank reads an equal share of the rows and the particles
are re-partitioned by reductions and one exchange (no rank reads the whole file; same physics,
summation order differs at round-off)."""
import json
import tomllib
from pathlib import Path

import numpy as np

from parsw.io.parallel_h5 import verify, write_blocks
from parsw.particles import FIELDS

FORMAT = "parsw-checkpoint-2"          # 2: digests on every dataset
OLD_FORMATS = ("parsw-checkpoint-1",)  # read without digests (their invariants are checked)
POSITIVE = ("volume", "depth", "hsml", "alpha", "hsml_coef")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message says what differs."""


def write_checkpoint(path, sim, case_text, output_state, parallel=None):
    """Collective. output_state: dict of rank-0 arrays ('arrays': name -> array), of this
    rank's blocks of arrays held in strips ('blocks': name -> rows, written in rank order) and
    'schedule' (JSON-able)."""
    p = sim.state
    comm = sim.domain.comm
    blocks = {f"fields/{k}": getattr(p, k) for k in FIELDS}
    blocks["stage/ax"], blocks["stage/ay"] = sim.acc
    if sim.physics.grad is not None:
        blocks["stage/grad"] = sim.physics.grad
    if sim.physics.dlnh is not None:
        blocks["stage/dlnh"] = sim.physics.dlnh
    # blocks of the output held in strips (the flood map's own columns, in rank order)
    blocks.update({f"output/{k}": np.asarray(v) for k, v in output_state.get("blocks", {}).items()})
    counts = np.array(comm.allgather(p.n), dtype=np.int64)
    extra = {"ranks/counts": counts, "ranks/edges": np.asarray(sim.domain.edges, dtype=float)}
    extra.update({f"output/{k}": np.asarray(v) for k, v in output_state.get("arrays", {}).items()})
    attrs = dict(time=sim.t, step=sim.step, case=case_text, n_ranks=comm.Get_size(), format=FORMAT,
                 schedule=json.dumps(output_state.get("schedule", {})),
                 water=json.dumps(sim.water_state()),
                 work_pending=int(sim.work_pending), axis=int(sim.domain.axis))
    write_blocks(path, comm, blocks, attrs=attrs, extra=extra, parallel=parallel)


def _differences(case, text):
    """'[section] key = there vs here' lines where the checkpoint's case differs from `case`
    (the [run] and [output] sections may differ: a restart may run longer or write otherwise).
    The checkpoint's case is read as if beside `case`'s file: its relative files ([bed] dem,
    [friction] manning_map) are found where the run finds them, whatever the working folder."""
    from parsw import config
    try:
        where = str(Path(case.path).parent / "<checkpoint case>")
        old = config.from_dict(tomllib.loads(text), where).as_dict()
    except (tomllib.TOMLDecodeError, config.CaseError) as e:
        return [f"its case text is not a valid case ({e})"]
    new = case.as_dict()
    out = []
    for section in new:
        if section in ("run", "output", "parallel"):
            continue
        a, b = old.get(section, {}), new[section]
        for key in sorted(set(a) | set(b)):
            if section == "case" and key == "name":
                continue
            if a.get(key) != b.get(key):
                out.append(f"[{section}] {key} = {a.get(key)!r} in the checkpoint, {b.get(key)!r} here")
    return out


def check_checkpoint(path, case, comm=None):
    """Open and validate a checkpoint for `case`, every rank of comm a share of it (None: one
    process reads it all): the metadata, then each rank the digests of its share of the blocks
    and the invariants of its share of the rows, then the global ids' uniqueness by one exchange
    (each id checked on the rank id % P). Collective. Returns its attributes; raises
    CheckpointError on every rank, saying what is wrong."""
    from parsw.parallel.mpi import MPI
    comm = MPI.COMM_SELF if comm is None else comm
    rank, size = comm.Get_rank(), comm.Get_size()
    path = Path(path)

    def agree(fn):
        try:
            out, err = fn(), None
        except CheckpointError as e:
            out, err = None, str(e)
        except Exception as e:          # noqa: BLE001 - h5py raises OSError, KeyError, ...
            out, err = None, (f"{path}: not a readable checkpoint ({type(e).__name__}: {e})")
        errs = [e for e in comm.allgather(err) if e] if size > 1 else [err] if err else []
        if errs:
            raise CheckpointError(errs[0])
        return out
    attrs = agree(lambda: _check_layout(path, case))
    gids = agree(lambda: _check_share(path, attrs, rank, size))
    agree(lambda: _check_unique(path, gids, comm, size))
    attrs.pop("_counts", None)
    diff = _differences(case, str(attrs.get("case", "")))
    if diff:
        raise CheckpointError(f"{path}: made for another case: " + "; ".join(diff))
    return attrs


def _check_layout(path, case):
    """The checkpoint's attributes, after checking its format, datasets and their lengths (no
    data read)."""
    import h5py
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    with h5py.File(path, "r") as f:
        attrs = {k: f.attrs[k] for k in f.attrs}
        if attrs.get("format") != FORMAT and attrs.get("format") not in OLD_FORMATS:
            raise CheckpointError(f"{path}: not a parsw checkpoint (format attribute "
                                  f"{attrs.get('format')!r}, expected {FORMAT!r})")
        missing = [k for k in FIELDS if _dataset(f, k) not in f]
        missing += [k for k in ("stage/ax", "stage/ay", "ranks/counts", "ranks/edges") if k not in f]
        if case.numerics.kernel_shape == "elliptic" and "stage/grad" not in f:
            missing.append("stage/grad")
        if missing:
            raise CheckpointError(f"{path}: incompatible checkpoint: missing {', '.join(missing)}")
        counts = f["ranks/counts"][...]
        n = int(counts.sum())
        bad = [k for k in FIELDS if f[_dataset(f, k)].shape[0] != n]
        if bad:
            raise CheckpointError(f"{path}: corrupt checkpoint: fields {', '.join(bad)} do not "
                                  f"hold the {n} particles of /ranks/counts")
        if np.any(counts < 0) or int(attrs.get("n_ranks", len(counts))) != len(counts):
            raise CheckpointError(f"{path}: damaged checkpoint: /ranks/counts {counts.tolist()} "
                                  f"does not match n_ranks = {attrs.get('n_ranks')}")
        edges = f["ranks/edges"][...]
        if edges.shape != (len(counts) + 1,) or np.any(np.diff(edges) < 0):
            raise CheckpointError(f"{path}: damaged checkpoint: /ranks/edges is not "
                                  f"{len(counts) + 1} increasing strip edges")
    attrs["_counts"] = counts
    return attrs


def _check_share(path, attrs, rank, size):
    """This rank's share: the digests of the blocks b with b % size == rank (format 2), and the
    invariants of the rows n rank / size .. n (rank + 1) / size; returns those rows' ids."""
    import h5py
    counts = attrs["_counts"]
    n = int(counts.sum())
    lo, hi = n * rank // size, n * (rank + 1) // size
    with h5py.File(path, "r") as f:
        if attrs.get("format") == FORMAT:
            bad, missing = verify(f, counts, (rank, size))
            if missing:
                raise CheckpointError(f"{path}: damaged checkpoint: no digest on "
                                      f"{', '.join(missing)}")
            if bad:
                raise CheckpointError(f"{path}: damaged checkpoint: {', '.join(bad)} do not "
                                      "match their digests (the file changed after it was written)")
        for k in FIELDS:
            name = _dataset(f, k)
            a = f[name][lo:hi]
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                i = lo + int(np.flatnonzero(~np.isfinite(a))[0])
                raise CheckpointError(f"{path}: damaged checkpoint: {name} is not finite at row {i}")
            if k in POSITIVE and np.any(a <= 0):
                j = int(np.flatnonzero(a <= 0)[0])
                raise CheckpointError(f"{path}: damaged checkpoint: {name} = {a[j]!r} at row "
                                      f"{lo + j}, expected > 0")
        for name in ("stage/ax", "stage/ay", "stage/grad", "stage/dlnh"):
            if name in f and not np.all(np.isfinite(f[name][lo:hi])):
                raise CheckpointError(f"{path}: damaged checkpoint: {name} is not finite")
        return f[_dataset(f, "gid")][lo:hi]


def _check_unique(path, gids, comm, size):
    """Duplicate global ids over all ranks' shares: each id sent to rank id % size."""
    gids = np.asarray(gids, dtype=np.int64)
    if size > 1:
        dest = gids % size
        got = comm.alltoall([gids[dest == r] for r in range(size)])
        gids = np.concatenate(got)
    if np.unique(gids).size != gids.size:
        raise CheckpointError(f"{path}: damaged checkpoint: fields/gid has duplicate global ids")


# fields renamed since older checkpoints were written: new name -> old name
RENAMED = {"volume": "mass"}


def _dataset(f, name):
    """The dataset of field `name` in checkpoint f (its old name in files written before a rename)."""
    key = f"fields/{name}"
    if key not in f and name in RENAMED and f"fields/{RENAMED[name]}" in f:
        return f"fields/{RENAMED[name]}"
    return key


def read_checkpoint(path, comm):
    """Collective, after check_checkpoint: this rank's share (its own block at the same rank
    count, an equal share of the rows at another). Returns dict(fields, ax, ay, grad, dlnh,
    edges (None when re-partitioned), time, step, output arrays, schedule)."""
    import h5py
    rank, size = comm.Get_rank(), comm.Get_size()
    with h5py.File(path, "r") as f:
        counts = f["ranks/counts"][...]
        same = len(counts) == size
        if same:
            lo = int(counts[:rank].sum())
            sl = slice(lo, lo + int(counts[rank]))
        else:           # an equal share of the rows; Simulation sends each particle to its strip
            n = int(counts.sum())
            sl = slice(n * rank // size, n * (rank + 1) // size)
        fields = {k: f[_dataset(f, k)][sl] for k in FIELDS}
        ax, ay = f["stage/ax"][sl], f["stage/ay"][sl]
        grad = f["stage/grad"][sl] if "stage/grad" in f else None
        dlnh = f["stage/dlnh"][sl] if "stage/dlnh" in f else None
        # the flood map's layers are read by their owners' columns (Output.restore), not here
        out = {k: f[f"output/{k}"][...] for k in f["output"] if not k.startswith("flood_")} \
            if "output" in f else {}
        layers = [k for k in f["output"] if k.startswith("flood_")] if "output" in f else []
        return dict(fields=fields, ax=ax, ay=ay, grad=grad, dlnh=dlnh,
                    edges=f["ranks/edges"][...] if same else None,
                    time=float(f.attrs["time"]), step=int(f.attrs["step"]), output=out,
                    path=str(path), output_layers=layers,
                    schedule=json.loads(str(f.attrs["schedule"])),
                    water=json.loads(str(f.attrs["water"])) if "water" in f.attrs else None,
                    work_pending=bool(f.attrs.get("work_pending", 1)),
                    axis=int(f.attrs.get("axis", 0)))
