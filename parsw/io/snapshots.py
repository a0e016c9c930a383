"""Particle snapshots: snapshots/snap_NNNNNN.h5 written by all ranks together, with an XDMF index
(snapshots.xdmf: the time series ParaView opens; snap_NNNNNN.xdmf: one snapshot).

Each snapshot file holds, under /particles, one row per particle:
  xyz (n, 3)       position (x, y, surface elevation), the XDMF geometry
  velocity (n, 3)  (vx, vy, 0) [m/s]
  depth, eta, bed, speed, vx, vy, hsml, volume, rank, gid, and `vertex` (0..n-1, the XDMF
  polyvertex topology)
with attributes time [s], step, and the case file's text."""
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path
from parsw.io.parallel_h5 import block_offset, write_blocks
from parsw.io.raster import plain

# name -> (meaning, unit): the attributes listed in the XDMF files
SCALARS = {
    "depth": ("water depth h", "m"),
    "eta": ("surface elevation h + bed", "m"),
    "bed": ("bed elevation b at the particle (0 on a flat bed)", "m"),
    "speed": ("|v|", "m/s"),
    "hsml": ("smoothing length l", "m"),
    "volume": ("water volume of the particle", "m^3"),
    "rank": ("owning MPI rank", "-"),
    "gid": ("global particle id", "-"),
}


def particle_blocks(p, rank, bed=None):
    """This rank's rows of a snapshot from its Particles."""
    n = p.n
    b = np.zeros(n) if bed is None else bed
    eta = p.depth + b
    return {
        "particles/xyz": np.column_stack([p.x, p.y, eta]),
        "particles/velocity": np.column_stack([p.vx, p.vy, np.zeros(n)]),
        "particles/depth": p.depth, "particles/eta": eta, "particles/vx": p.vx,
        "particles/vy": p.vy, "particles/hsml": p.hsml, "particles/volume": p.volume,
        "particles/bed": np.ascontiguousarray(b, dtype=np.float64),
        "particles/speed": np.hypot(p.vx, p.vy),
        "particles/rank": np.full(n, rank, dtype=np.int32), "particles/gid": p.gid,
    }


class Snapshots:
    """Writes numbered snapshots into out/snapshots and keeps the XDMF series up to date."""

    def __init__(self, out, comm, case_text, parallel=None):
        self.out = Path(out)
        self.dir = self.out / "snapshots"
        self.comm = comm
        self.case_text = case_text
        self.parallel = parallel
        self.series = []          # (time, file name, count), on every rank
        self.number = 0           # of the next snapshot
        if comm.Get_rank() == 0:
            self.dir.mkdir(parents=True, exist_ok=True)
        comm.Barrier()

    def write(self, sim, bed=None):
        """Collective: one snapshot of sim's particles at sim.t. Returns its path."""
        k = self.number
        self.number += 1
        name = f"snap_{k:06d}.h5"
        path = self.dir / name
        blocks = particle_blocks(sim.state, self.comm.Get_rank(), bed)
        n = sim.count()
        first = block_offset(self.comm, sim.state.n)      # the polyvertex ids, a block per rank
        blocks["particles/vertex"] = np.arange(first, first + sim.state.n, dtype=np.int64)
        write_blocks(path, self.comm, blocks,
                     attrs=dict(time=sim.t, step=sim.step, case=self.case_text),
                     parallel=self.parallel)
        self.series.append((float(sim.t), name, int(n)))
        if self.comm.Get_rank() == 0:
            write_xdmf(self.dir / f"snap_{k:06d}.xdmf", [(sim.t, name, n)], "")
            write_xdmf(self.out / "snapshots.xdmf", self.series, "snapshots/")
        return path

    def state(self):
        return list(self.series)

    def restore(self, series):
        """Continue a series after a restart: numbering goes on; entries whose files are not in
        this output folder (a restart into a new folder) are left out of the index."""
        self.number = len(series)
        self.series = [tuple(s) for s in series if (self.dir / s[1]).exists()]


def _grid(t, file, n, timed=True):
    def item(ds, dims):
        return (f'<DataItem Dimensions="{dims}" NumberType="{"Int" if ds in ("rank", "gid", "vertex") else "Float"}" '
                f'Precision="8" Format="HDF">{file}:/particles/{ds}</DataItem>')
    lines = [f'<Grid Name="particles" GridType="Uniform">',
             *([f'<Time Value="{plain(t)}"/>'] if timed else []),
             f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">',
             item("vertex", f"{n} 1"), '</Topology>',
             '<Geometry GeometryType="XYZ">', item("xyz", f"{n} 3"), '</Geometry>',
             '<Attribute Name="velocity" AttributeType="Vector" Center="Node">',
             item("velocity", f"{n} 3"), '</Attribute>']
    for name in SCALARS:
        lines += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">',
                  item(name, str(n)).replace('Precision="8"', 'Precision="4"') if name == "rank"
                  else item(name, str(n)), '</Attribute>']
    lines.append('</Grid>')
    return lines


def write_xdmf(path, series, prefix):
    """XDMF 3 index of snapshots (t, file, count), files relative to the index's folder."""
    if len(series) == 1 and prefix == "":
        t, f, n = series[0]
        body = _grid(t, f, n, timed=False)     # one snapshot: time is in the HDF5 attributes
    else:
        body = ['<Grid Name="series" GridType="Collection" CollectionType="Temporal">']
        for t, f, n in series:
            body += _grid(t, prefix + f, n)
        body.append('</Grid>')
    text = '<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n<Domain>\n' + "\n".join(body) + \
        '\n</Domain>\n</Xdmf>\n'
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
