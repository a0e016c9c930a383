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
         inputs (JSON: "[section] key" -> file and SHA-256 of every input file the case names:
         [bed] dem, [friction] manning_map, the boundary sides' series files, any other key
         whose value is a file relative to the case file), digest (the SHA-256 of all the other
         attributes, io/parallel_h5.attrs_digest)
Every dataset has the CRC-32 of each rank's block in the file's digest table, /_digests/names,
crc32 and rows (datasets: an attribute of one digest per rank passes HDF5's 64 KiB limit near
8,000 ranks; io/parallel_h5.py). A restart refuses a
file whose data or attributes do not match their digests, that breaks an invariant (a non-finite
or non-positive field where it must be positive, duplicate global ids, counts that do not add
up, a time or step that is not finite and >= 0), or whose input files changed since (same names,
other contents), naming the dataset, attribute or file. Files of the older formats (1: no
digests, 2: the datasets' digests only, 3: the datasets' digests as attributes of each) are read
as they are, but a file whose datasets or attributes carry digests cannot claim a format without
them.
Restarted at the same rank count, each rank takes back its own block in its own order, so the
run continues bit for bit. At another rank count each rank reads an equal share of the rows and the particles
are re-partitioned by reductions and one exchange (no rank reads the whole file; same physics,
summation order differs at round-off)."""
import hashlib
import json
import os
import tomllib
from pathlib import Path

import h5py
import numpy as np

from parsw import config
from parsw.boundaries import SIDE_KEYS
from parsw.checks import beside_case
from parsw.io.parallel_h5 import DIGESTS, attrs_digest, verify, write_blocks
from parsw.named_tables import footprint_files
from parsw.parallel.mpi import MPI
from parsw.particles import FIELDS
from parsw.schema import SCHEMA

FORMAT = "parsw-checkpoint-4"          # 4: the datasets' digests in a table of datasets
FORMAT_3 = "parsw-checkpoint-3"        # the datasets' digests as attributes, the attributes and
                                       # the input files digested too
FORMAT_2 = "parsw-checkpoint-2"        # digests on every dataset, none on the attributes
FORMAT_1 = "parsw-checkpoint-1"        # no digests (their invariants are checked)
OLD_FORMATS = (FORMAT_3, FORMAT_2, FORMAT_1)
DIGESTED_ATTRS = (FORMAT, FORMAT_3)    # the formats whose attributes carry their digest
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
    # rank 0 reads the input files (one digest per file, kept while the file is unchanged)
    inputs = comm.bcast(json.dumps(input_digests(sim.case)) if comm.Get_rank() == 0 else None,
                        root=0)
    attrs = dict(time=sim.t, step=sim.step, case=case_text, n_ranks=comm.Get_size(), format=FORMAT,
                 schedule=json.dumps(output_state.get("schedule", {})),
                 water=json.dumps(sim.water_state()),
                 work_pending=int(sim.work_pending), axis=int(sim.domain.axis), inputs=inputs)
    attrs["digest"] = attrs_digest(attrs)
    write_blocks(path, comm, blocks, attrs=attrs, extra=extra, parallel=parallel)


def input_files(case):
    """[(label "[section] key", path)] of every file the case names: the schema's keys whose
    value is a file relative to the case file ([bed] dem, [friction] manning_map, [measured]
    gauges, ...) with the .prj beside an ESRI grid, and the boundary sides' series given as file
    names."""
    out = []
    for section, table in SCHEMA.items():
        values = getattr(case, section, None)
        for key, (_, _, meaning) in table.items():
            v = getattr(values, key, None)
            if "relative to the case file" in meaning and isinstance(v, str) and v:
                f = beside_case(case.path, v)
                out.append((f"[{section}] {key}", f))
                if f.suffix.lower() == ".asc" and f.with_suffix(".prj").is_file():
                    # an ESRI grid's CRS beside it (the flood map's rasters take the DEM's)
                    out.append((f"[{section}] {key} (its .prj)", f.with_suffix(".prj")))
    for side, sub in sorted(case.boundary.items()):
        keys = SIDE_KEYS[getattr(case.domain, side)]
        for key, v in sorted(sub.items()):
            if keys[key][1] and isinstance(v, str):       # a series given as a file name
                out.append((f"[boundary.{side}] {key}", beside_case(case.path, v)))
    for name, spec in sorted(getattr(case, "sources", {}).items()):
        if isinstance(spec.get("discharge"), str):          # a source's series file
            out.append((f"[sources.{name}] discharge", beside_case(case.path, spec["discharge"])))
    seen = set()
    for _, (name, v) in sorted(getattr(case, "zone_files", {}).items()):
        if name not in seen:                              # a zone file of several polygons
            seen.add(name)
            out.append((f"[friction.zones] {name}", beside_case(case.path, v)))
    b = getattr(case, "buildings", None)
    if b is not None and (b.files or b.folder):
        for f in footprint_files(b, case.path):
            out.append((f"[buildings] {os.path.relpath(f, Path(case.path).parent)}", Path(f)))
    return out


_DIGESTS = {}        # (path, inode, size, mtime) -> SHA-256: each file read once while unchanged


def file_digest(path):
    """SHA-256 (hex) of a file's contents, or None where it cannot be read."""
    try:
        st = Path(path).stat()
        key = (str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
        if key not in _DIGESTS:
            h = hashlib.sha256()
            with open(path, "rb") as f:
                while chunk := f.read(1 << 20):
                    h.update(chunk)
            _DIGESTS[key] = h.hexdigest()
        return _DIGESTS[key]
    except OSError:
        return None


def input_digests(case):
    """{label: {"file": path, "sha256": digest}} of the case's input files (input_files)."""
    return {label: dict(file=str(p), sha256=file_digest(p)) for label, p in input_files(case)}


def _differences(case, text):
    """'[section] key = there vs here' lines where the checkpoint's case differs from `case`
    (the [run] and [output] sections may differ: a restart may run longer or write otherwise).
    The checkpoint's case is read as if beside `case`'s file: its relative files ([bed] dem,
    [friction] manning_map) are found where the run finds them, whatever the working folder."""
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
    agree(lambda: _check_inputs(path, attrs, case) if rank == 0 else None)   # rank 0 reads them
    return attrs


def _check_layout(path, case):
    """The checkpoint's attributes, after checking its format, datasets and their lengths (no
    data read)."""
    if not path.exists():
        raise CheckpointError(f"{path}: no such checkpoint file")
    if not path.is_file():
        raise CheckpointError(f"{path}: not a regular file (expected a checkpoint file)")
    with h5py.File(path, "r") as f:
        attrs = {k: f.attrs[k] for k in f.attrs}
        _check_format(path, f, attrs)
        _check_attributes(path, attrs)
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


def _check_format(path, f, attrs):
    """The format attribute: the current one with its attributes' digest matching, or an older
    one that the file's contents do not contradict (no digests where that format had none)."""
    fmt = attrs.get("format")
    if fmt != FORMAT and fmt not in OLD_FORMATS:
        raise CheckpointError(f"{path}: not a parsw checkpoint (format attribute {fmt!r}, "
                              f"expected {FORMAT!r})")
    if fmt in DIGESTED_ATTRS:
        if "digest" not in attrs or "inputs" not in attrs:
            raise CheckpointError(f"{path}: damaged checkpoint: no digest of its attributes "
                                  f"(expected the attributes 'digest' and 'inputs' of {fmt!r})")
        if str(attrs["digest"]) != attrs_digest(attrs):
            raise CheckpointError(f"{path}: damaged checkpoint: its attributes do not match their "
                                  "digest (an attribute changed after the file was written)")
        return
    if "digest" in attrs or "inputs" in attrs:
        raise CheckpointError(f"{path}: damaged checkpoint: format attribute {fmt!r}, but its "
                              f"attributes carry the digests of {FORMAT!r}")
    if fmt == FORMAT_1:
        digested = [n.decode() for n in f[f"{DIGESTS}/names"][...]] \
            if f"{DIGESTS}/names" in f else []
        f.visititems(lambda name, obj: digested.append(name) if isinstance(obj, h5py.Dataset)
                     and "crc32" in obj.attrs else None)
        if digested:
            raise CheckpointError(f"{path}: damaged checkpoint: format attribute {fmt!r} (no "
                                  f"digests), but its datasets carry digests ({digested[0]}, ...)")


def _check_attributes(path, attrs):
    """time, step, n_ranks and the JSON attributes: values a run can continue from."""
    def bad(name, expected):
        return CheckpointError(f"{path}: damaged checkpoint: attribute {name} = "
                               f"{attrs.get(name)!r}; expected {expected}")
    for name in ("time", "step", "n_ranks", "schedule"):
        if name not in attrs:
            raise CheckpointError(f"{path}: incompatible checkpoint: no attribute {name}")
    t = np.asarray(attrs["time"])
    if t.shape != () or t.dtype.kind not in "fiu" or not (np.isfinite(t) and t >= 0):
        raise bad("time", "a finite time >= 0 [s]")
    for name, lo in (("step", 0), ("n_ranks", 1)):
        v = np.asarray(attrs[name])
        if v.shape != () or v.dtype.kind not in "iu" or int(v) < lo:
            raise bad(name, f"an integer >= {lo}")
    for name in ("schedule", "water", "inputs"):
        if name in attrs:
            try:
                json.loads(str(attrs[name]))
            except ValueError:
                raise bad(name, "a JSON document") from None


def _check_inputs(path, attrs, case):
    """The input files the checkpoint's run read: each one the case still names must have the
    same contents (a DEM, Manning map or hydrograph edited under the same name would change the
    run it continues)."""
    if "inputs" not in attrs:
        return                              # older formats recorded none
    then = json.loads(str(attrs["inputs"]))
    for label, now in input_digests(case).items():
        was = then.get(label) if isinstance(then, dict) else None
        if not isinstance(was, dict) or was.get("sha256") is None:
            continue                        # not named then: the case comparison reports it
        if now["sha256"] is None:
            raise CheckpointError(f"{path}: {label} = {now['file']}: the input file cannot be "
                                  "read; expected the file the checkpoint's run read")
        if now["sha256"] != was["sha256"]:
            raise CheckpointError(f"{path}: made from other input files: {label} = {now['file']} "
                                  "changed since the checkpoint was written (other contents "
                                  "under the same name); expected the file the checkpoint's run "
                                  "read, or a run from the start")


def _check_share(path, attrs, rank, size):
    """This rank's share: the digests of the blocks b with b % size == rank (formats 2-4), and the
    invariants of the rows n rank / size .. n (rank + 1) / size; returns those rows' ids."""
    counts = attrs["_counts"]
    n = int(counts.sum())
    lo, hi = n * rank // size, n * (rank + 1) // size
    with h5py.File(path, "r") as f:
        if attrs.get("format") in (FORMAT, FORMAT_3, FORMAT_2):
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
