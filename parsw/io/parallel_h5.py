"""One HDF5 file from all ranks: each rank writes its block of every per-particle dataset.

With h5py built on parallel HDF5 the ranks open the file together (driver "mpio") and each writes
its own rows. Without it, on several ranks, the ranks write in turn (rank 0 creates the file and
every dataset, then each rank opens it and writes its own rows: no rank ever holds another's
rows; one notice per run); one rank alone builds the file in memory and writes it in one plain
write (up to IMAGE_MAX, else through HDF5 directly). Every file's
size is checked against the disk's free space first (_room, _write_alone: a full disk is one
OSError, not HDF5's failures at close). Either way the file is written under a temporary name
and renamed when complete, so a reader never sees half a file (io/atomic.py).

Every dataset has its digest in the file's digest table (`_digests/`, DIGESTS: datasets, not
attributes, which HDF5 limits to 64 KiB, near 8,000 ranks' digests; files written before it
carry a `crc32` attribute on each dataset): the CRC-32 of each rank's block of rows (in rank
order) with the blocks' row counts, or of the whole array for datasets written by rank 0 alone;
`verify` recomputes them, so a file damaged after it was written is found (checkpoint restarts
refuse it); `attrs_digest` is the digest of a file's attributes (checkpoints carry it)."""
import hashlib
import json
import os
import sys
import zlib
from pathlib import Path

import h5py
import numpy as np

from parsw.io.atomic import TEMPORARY, CollectiveOSError, open_for_writing, temporary_beside

_noticed = False


def has_mpio():
    return bool(h5py.get_config().mpi)


def _notice(comm):
    global _noticed
    if not _noticed and comm.Get_rank() == 0:
        print("parsw: h5py has no MPI support here: the ranks write each HDF5 file in turn",
              file=sys.stderr, flush=True)
    _noticed = True


def write_blocks(path, comm, blocks, attrs=None, extra=None, parallel=None, dataset_attrs=None):
    """Write `blocks` (name -> this rank's rows, same names and trailing shapes on every rank)
    as datasets concatenated in rank order, file attributes `attrs`, rank 0's `extra`
    (name -> array, written as given; keep it small: it is not spread over the ranks) and
    `dataset_attrs` (name -> {attribute: value}, the same on every rank). Collective; returns
    the row offset of this rank's block. A dataset name may contain '/' (groups). `parallel`:
    None = mpio when available (and more than one rank)."""
    path = Path(path)
    rank, size = comm.Get_rank(), comm.Get_size()
    # rows of every block on every rank: blocks may differ in length (particles, raster columns)
    rows = np.array(comm.allgather([int(np.asarray(a).shape[0]) for a in blocks.values()]),
                    dtype=np.int64).reshape(size, len(blocks))
    offsets = {name: int(rows[:rank, j].sum()) for j, name in enumerate(blocks)}
    totals = {name: int(rows[:, j].sum()) for j, name in enumerate(blocks)}
    split = {name: rows[:, j] for j, name in enumerate(blocks)}
    first = next(iter(blocks))
    offset = offsets[first]
    tmp = _temporary(comm, path)
    # one rank alone writes without mpio: the in-memory image survives a full disk (_write_alone)
    use_mpio = (has_mpio() if parallel is None else parallel) and size > 1
    # the digests of every rank's blocks, known to all ranks (attribute writes are collective)
    mine = [crc32(np.asarray(a)) for a in blocks.values()]
    crcs = dict(zip(blocks, np.array(comm.allgather(mine), dtype=np.int64).T))
    extra_crc = {name: np.array([crc32(np.asarray(a))], dtype=np.int64)
                 for name, a in (extra or {}).items()} if rank == 0 else None
    crcs.update(comm.bcast(extra_crc, root=0))
    table = _table(crcs, split, blocks, extra or {}, size)
    need = _room(comm, tmp, [blocks, extra or {}], len(blocks) + len(extra or {}))
    err = None
    if use_mpio:
        try:
            with h5py.File(tmp, "w", driver="mpio", comm=comm) as f:
                _attrs(f, attrs)
                dsets = {}
                for name, a in blocks.items():   # creation is collective: same order everywhere
                    a = np.asarray(a)
                    dsets[name] = f.create_dataset(name, shape=(totals[name],) + a.shape[1:],
                                                   dtype=a.dtype)
                for name, a in (extra or {}).items():
                    a = np.asarray(a)
                    dsets[name] = f.create_dataset(name, shape=a.shape, dtype=a.dtype)
                for name, a in blocks.items():
                    if a.shape[0]:
                        dsets[name][offsets[name]:offsets[name] + a.shape[0]] = a
                if rank == 0:
                    for name, a in (extra or {}).items():
                        dsets[name][...] = a
                _digest_table(f, table, write=rank == 0)
                for name in dsets:
                    for k, v in (dataset_attrs or {}).get(name, {}).items():
                        dsets[name].attrs[k] = v
        except Exception as e:          # noqa: BLE001 - reported on every rank below
            err = f"{type(e).__name__}: {e}"
    elif size > 1:
        _notice(comm)

        def create(f):                  # rank 0: the attributes, every dataset and rank 0's extra
            _attrs(f, attrs)
            for name, a in blocks.items():
                a = np.asarray(a)
                d = f.create_dataset(name, shape=(totals[name],) + a.shape[1:], dtype=a.dtype)
                for k, v in (dataset_attrs or {}).get(name, {}).items():
                    d.attrs[k] = v
            for name, a in (extra or {}).items():
                f.create_dataset(name, data=np.asarray(a))
            _digest_table(f, table)

        def own(f):                     # this rank's rows of every dataset
            for name, a in blocks.items():
                a = np.asarray(a)
                if a.shape[0]:
                    f[name][offsets[name]:offsets[name] + a.shape[0]] = a
        err = _in_turn(comm, tmp, create, own)
    else:
        def fill(f):
            _attrs(f, attrs)
            for name, a in blocks.items():
                d = f.create_dataset(name, data=np.asarray(a))
                for k, v in (dataset_attrs or {}).get(name, {}).items():
                    d.attrs[k] = v
            for name, a in (extra or {}).items():
                f.create_dataset(name, data=np.asarray(a))
            _digest_table(f, table)
        err = _write_alone(tmp, fill, need)
    _settle(comm, err, tmp, path)
    return offset


# the digest table of a file written by write_blocks: the datasets' names, the CRC-32 of each
# rank's block of each (in rank order) and the blocks' rows (-1: one digest of the whole array,
# in the first column); datasets, not attributes, whose size is limited to 64 KiB
DIGESTS = "_digests"


def _table(crcs, split, blocks, extra, size):
    """(names, crc32, rows) of the digest table (every rank holds it: the digests are
    allgathered)."""
    names = list(blocks) + list(extra)
    crc = np.zeros((len(names), size), dtype=np.int64)
    rows = np.full((len(names), size), -1, dtype=np.int64)
    for i, name in enumerate(names):
        c = np.asarray(crcs[name], dtype=np.int64).ravel()
        crc[i, :c.size] = c
        if name in blocks:
            rows[i] = split[name]
    return np.array([n.encode() for n in names], dtype="S"), crc, rows


def _digest_table(f, table, write=True):
    """Create the digest table's datasets in open file f (with mpio every rank creates them,
    `write` on one rank only fills them)."""
    for key, a in zip(("names", "crc32", "rows"), table):
        d = f.create_dataset(f"{DIGESTS}/{key}", shape=a.shape, dtype=a.dtype)
        if write and a.size:
            d[...] = a


def _read_table(f):
    """{dataset name: (crc32 array, rows or None: a whole-array digest)} of the digest table of
    open file f ({} where it has none: files whose datasets carry crc32 attributes)."""
    if f"{DIGESTS}/names" not in f:
        return {}
    names = [n.decode() for n in f[f"{DIGESTS}/names"][...]]
    crc, rows = f[f"{DIGESTS}/crc32"][...], f[f"{DIGESTS}/rows"][...]
    return {n: ((crc[i, :1], None) if rows[i, 0] < 0 else (crc[i], rows[i]))
            for i, n in enumerate(names)}


TURN_TAG = 47                   # the token passed from rank to rank by _in_turn


def _in_turn(comm, tmp, create, own):
    """Several ranks without mpio: rank 0 opens the file `tmp` new, create(f) makes its
    attributes and datasets, own(f) writes rank 0's part; then each rank in rank order opens it
    and writes its own part (own(f)), passing a token to the next. After a failure the ranks
    behind skip their writes. Returns this rank's error text or None (_settle joins them)."""
    rank, size = comm.Get_rank(), comm.Get_size()
    failed = np.zeros(1, dtype=np.int64)        # 1: a rank before this one failed
    if rank > 0:
        comm.Recv(failed, source=rank - 1, tag=TURN_TAG)
    err = None
    if not failed[0]:
        try:
            with h5py.File(tmp, "w" if rank == 0 else "r+") as f:
                if rank == 0:
                    create(f)
                own(f)
        except Exception as e:          # noqa: BLE001 - reported on every rank by _settle
            err = f"{type(e).__name__}: {e}"
            failed[0] = 1
    if rank < size - 1:
        comm.Send(failed, dest=rank + 1, tag=TURN_TAG)
    return err


class Deferred:
    """A block made only when it is written (write_columns), so that a rank holds one dataset's
    block at a time: its shape and dtype, and make() giving the array."""

    def __init__(self, shape, dtype, make):
        self.shape, self.dtype, self.make = tuple(shape), np.dtype(dtype), make

    @property
    def nbytes(self):
        return int(np.prod(self.shape)) * self.dtype.itemsize


def _made(a):
    """The array of a block (a Deferred one made now)."""
    return a.make() if isinstance(a, Deferred) else np.asarray(a)


def _spec(a):
    """A block's (shape, dtype) without making it."""
    if isinstance(a, Deferred):
        return a.shape, a.dtype
    a = np.asarray(a)
    return a.shape, a.dtype


def write_columns(path, comm, blocks, first, total, attrs=None, dataset_attrs=None, parallel=None,
                  along=1):
    """Write `blocks` (name -> this rank's (rows, columns) array, its columns starting at
    `first` of `total`; the ranks' columns together cover 0 .. total - 1 once) as (rows, total)
    datasets, with file attributes `attrs` and `dataset_attrs` (name -> {attribute: value}).
    along = 0: the ranks' blocks are rows instead (first of total rows; (total, columns)).
    A block may be a Deferred one, made only when its dataset is written (one at a time).
    With mpio each rank writes its own columns; without it the ranks write them in turn (one
    notice). Collective; whole or not at all."""
    path = Path(path)
    size = comm.Get_size()
    tmp = _temporary(comm, path)
    use_mpio = (has_mpio() if parallel is None else parallel) and size > 1
    need = _room(comm, tmp, [blocks], len(blocks))
    err = None

    def create(f, name, a):
        shape, dtype = _spec(a)
        shape = (shape[0], total) if along == 1 else (total, shape[1])
        d = f.create_dataset(name, shape=shape, dtype=dtype)
        for k, v in (dataset_attrs or {}).get(name, {}).items():
            d.attrs[k] = v
        return d

    def own(f):                         # this rank's columns of every dataset, one at a time
        for name, a in blocks.items():
            if _spec(a)[0][along]:
                _put(f[name], _made(a), first, along)
    if use_mpio:
        try:
            with h5py.File(tmp, "w", driver="mpio", comm=comm) as f:
                _attrs(f, attrs)
                for name, a in blocks.items():
                    create(f, name, a)
                own(f)
        except Exception as e:          # noqa: BLE001 - reported on every rank below
            err = f"{type(e).__name__}: {e}"
    elif size > 1:
        _notice(comm)

        def create_all(f):
            _attrs(f, attrs)
            for name, a in blocks.items():
                create(f, name, a)
        err = _in_turn(comm, tmp, create_all, own)
    else:
        def fill(f):
            _attrs(f, attrs)
            for name, a in blocks.items():
                create(f, name, a)
            own(f)
        err = _write_alone(tmp, fill, need)
    _settle(comm, err, tmp, path)


# HDF5 on a full disk fails badly: the write errors surface at close, as "Exception ignored"
# tracebacks from h5py's deallocators, and the process may then crash (a segmentation fault
# with some h5py / HDF5 versions, the temporary file and the lock left behind).
# So the disk is checked before a file is begun, and a file written by one rank alone is built in
# memory and written with plain file I/O, where a full disk is one OSError (files up to
# IMAGE_MAX: the image costs about twice the file in memory for the moment it is written).
ROOM_OVERHEAD = 65536          # bytes: HDF5 superblock, object headers, attributes
ROOM_PER_DATASET = 4096
IMAGE_MAX = 256e6


def _room(comm, tmp, block_sets, n_datasets):
    """Collective: raise OSError on every rank if the disk that will hold `tmp` has less free
    space than the file needs (the blocks' bytes summed over the ranks, plus HDF5's overhead);
    returns that size [bytes]."""
    mine = sum(int(a.nbytes if isinstance(a, Deferred) else np.asarray(a).nbytes)
               for bs in block_sets for a in bs.values())
    need = comm.allreduce(mine) + ROOM_OVERHEAD + ROOM_PER_DATASET * n_datasets
    err = None
    if comm.Get_rank() == 0:
        try:
            st = os.statvfs(os.path.dirname(os.path.abspath(tmp)))
            free = st.f_bavail * st.f_frsize
            if free < need:
                err = (f"{Path(tmp).parent}: no space left on device for a file of "
                       f"{need / 1e6:.3g} MB ({free / 1e6:.3g} MB free)")
        except OSError:
            pass                        # no statvfs: the write itself reports
    err = comm.bcast(err, root=0)
    if err:
        if comm.Get_rank() == 0 and os.path.lexists(tmp):
            os.unlink(tmp)
        TEMPORARY.discard(tmp)
        raise CollectiveOSError(err)
    return need


def _temporary(comm, path):
    """Collective: the temporary file beside `path` that the write goes to, created by rank 0
    under an unpredictable name (io/atomic.py) and known to every rank; CollectiveOSError on
    every rank where it cannot be created."""
    tmp, err = None, None
    if comm.Get_rank() == 0:
        try:
            tmp = temporary_beside(path)
        except OSError as e:
            err = f"{path}: could not be written: {e.strerror or e}"
    tmp, err = comm.bcast((tmp, err), root=0)
    if err:
        raise CollectiveOSError(err)
    TEMPORARY.add(tmp)
    return tmp


def _write_alone(tmp, fill, size, image_max=None):
    """Write the HDF5 file `tmp` that fill(f) populates, of about `size` bytes: built in memory
    and written to disk in one plain write (flushed and synced), so that a full disk gives one
    OSError; above image_max (default IMAGE_MAX) by HDF5 directly (the free space was checked).
    Returns an error text or None."""
    if size > (IMAGE_MAX if image_max is None else min(image_max, IMAGE_MAX)):
        try:
            with h5py.File(tmp, "w") as f:
                fill(f)
        except Exception as e:          # noqa: BLE001 - reported on every rank by _settle
            return f"{type(e).__name__}: {e}"
        return None
    try:
        with h5py.File(f"{tmp}.image", "w", driver="core", backing_store=False) as f:
            fill(f)
            f.flush()
            image = f.id.get_file_image()
    except Exception as e:              # noqa: BLE001 - reported on every rank by _settle
        return f"{type(e).__name__}: {e}"
    try:
        with open_for_writing(tmp) as out:     # the exclusively created file, no link followed
            out.write(image)
            out.flush()
            os.fsync(out.fileno())
    except OSError as e:
        return f"{type(e).__name__}: {e}"
    return None


def _put(d, a, first, along):
    """Write block a into dataset d at column (along = 1) or row (along = 0) `first`."""
    if along == 1:
        d[:, first:first + a.shape[1]] = a
    else:
        d[first:first + a.shape[0], :] = a


def _settle(comm, err, tmp, path):
    """Collective end of a write: every rank's error (or none) known to all; on an error the
    temporary file removed and OSError raised on every rank, else it takes the final name."""
    errs = [e for e in comm.allgather(err) if e]
    if errs:
        if comm.Get_rank() == 0 and os.path.lexists(tmp):
            os.unlink(tmp)
        TEMPORARY.discard(tmp)
        raise CollectiveOSError(f"{path}: could not be written: {errs[0]}")
    if comm.Get_rank() == 0:
        os.replace(tmp, path)
    TEMPORARY.discard(tmp)
    comm.Barrier()


def block_offset(comm, n):
    """The first row of this rank's block of n rows in a file written by write_blocks (the rows
    of the ranks before it). Collective."""
    return int(comm.exscan(int(n)) or 0) if comm.Get_size() > 1 else 0


def _attrs(f, attrs):
    for k, v in (attrs or {}).items():
        f.attrs[k] = v


def crc32(a):
    """CRC-32 of an array's bytes (C order)."""
    a = np.ascontiguousarray(a)
    return zlib.crc32(memoryview(a).cast("B")) if a.size else 0


def verify(f, counts, share=(0, 1)):
    """Names of the datasets of open file f whose data does not match their digests: the file's
    digest table (DIGESTS: the blocks of each rank, or one digest of the whole array), or in
    files written before it a crc32 attribute on the dataset (blocks of `counts` rows per rank,
    of the `rows` attribute's counts where present, or one digest of the whole array; an
    attribute is read first); datasets without one are listed as missing in the second list.
    share = (k, n): check only blocks b with b % n == k, and whole-array digests only for k = 0
    (n ranks verify a file together, each reading 1 / n of it); default: everything."""
    k, n = share
    bad, missing = [], []
    table = _read_table(f)

    def blocks_of(obj, split):
        edges = np.concatenate([[0], np.cumsum(split)]).astype(int)
        for r in range(k, len(split), n):
            yield r, obj[edges[r]:edges[r + 1]]

    def visit(name, obj):
        if not isinstance(obj, h5py.Dataset) or name.startswith(DIGESTS + "/"):
            return
        want, rows = obj.attrs.get("crc32"), obj.attrs.get("rows")
        if want is None and name in table:
            want, rows = table[name]
        if want is None:
            if k == 0:
                missing.append(name)
            return
        want = np.asarray(want, dtype=np.int64).ravel()
        split = rows if rows is not None else counts
        shape = obj.shape
        if len(shape) and want.size == len(split) and shape[0] == int(np.sum(split)) and \
                (rows is not None or want.size != 1 or shape[0] == int(np.sum(counts))):
            if any(crc32(a) != want[r] for r, a in blocks_of(obj, split)):
                bad.append(name)
        elif want.size == 1:
            if k == 0 and crc32(obj[...]) != want[0]:
                bad.append(name)
        elif k == 0:
            bad.append(name)

    f.visititems(visit)
    return bad, missing


def attrs_digest(attrs, skip=("digest",)):
    """SHA-256 (hex) of a file's attributes (name -> value; the names in `skip` left out), the
    same for the values as written (Python or numpy scalars, strings) and as h5py reads them
    back: each value by its kind (text; integers; floats by their exact hexadecimal form) and
    shape, names sorted."""

    def canonical(v):
        if isinstance(v, bytes):
            return ["s", v.decode("utf-8", "surrogateescape")]
        if isinstance(v, str):
            return ["s", v]
        a = np.asarray(v)
        if a.dtype.kind == "f":
            return ["f", list(a.shape), [float(x).hex() for x in a.ravel()]]
        if a.dtype.kind in "iub":
            return ["i", list(a.shape), [int(x) for x in a.ravel()]]
        return ["o", list(a.shape), [str(x) for x in a.ravel()]]
    doc = {k: canonical(v) for k, v in attrs.items() if k not in skip}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
