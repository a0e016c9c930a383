"""The particle state as an HDF5 file written by all ranks together (io/parallel_h5.py: each
rank its own rows, in rank order; nothing is gathered to one rank) with its XDMF index, and
profiles as CSV."""
import json
from pathlib import Path

import h5py
import numpy as np

from parsw.io.atomic import atomic_path
from parsw.io.parallel_h5 import block_offset, write_blocks
from parsw.particles import FIELDS

# datasets written for the XDMF index only (what a user plots), left out by read_state:
# name -> (meaning, unit); velocity is (n, 3)
PLOTTED = {
    "eta": ("surface elevation h + bed", "m"),
    "bed": ("bed elevation b at the particle (0 on a flat bed)", "m"),
    "speed": ("|v|", "m/s"),
    "velocity": ("(vx, vy, 0)", "m/s"),
}


def write_state(path, comm, p, t, step, case_text, bed=None, parallel=None):
    """Collective: every field of each rank's Particles p, time, step and the case file's text,
    plus `xyz` (x, y, surface elevation: bed(x, y) + depth, bed 0 where None) and `vertex` for
    the XDMF index written beside it (final.xdmf), and the fields a user plots there (PLOTTED:
    eta, bed, speed, velocity). Rows are in rank order (read_state sorts them by global id)."""
    first = block_offset(comm, p.n)
    blocks, meta = {}, {}
    for name, (dtype, unit, meaning) in FIELDS.items():
        blocks[f"particles/{name}"] = np.ascontiguousarray(getattr(p, name), dtype=dtype)
        meta[f"particles/{name}"] = dict(unit=unit, meaning=meaning)
    b = np.zeros(p.n) if bed is None else \
        np.broadcast_to(np.asarray(bed(p.x, p.y), dtype=np.float64), (p.n,))
    eta = p.depth + b
    blocks["particles/xyz"] = np.column_stack([p.x, p.y, eta]) if p.n else np.empty((0, 3))
    blocks["particles/eta"] = np.ascontiguousarray(eta, dtype=np.float64)
    blocks["particles/bed"] = np.ascontiguousarray(b, dtype=np.float64)
    blocks["particles/speed"] = np.hypot(p.vx, p.vy)
    blocks["particles/velocity"] = np.column_stack([p.vx, p.vy, np.zeros(p.n)]) if p.n \
        else np.empty((0, 3))
    for name, (meaning, unit) in PLOTTED.items():
        meta[f"particles/{name}"] = dict(unit=unit, meaning=meaning)
    blocks["particles/vertex"] = np.arange(first, first + p.n, dtype=np.int64)
    write_blocks(path, comm, blocks, attrs=dict(time=t, step=step, case=case_text),
                 parallel=parallel, dataset_attrs=meta)
    n = int(comm.allreduce(int(p.n)))
    if comm.Get_rank() == 0:
        write_state_xdmf(Path(path).with_suffix(".xdmf"), Path(path).name, n)


def write_state_xdmf(path, h5name, n):
    """XDMF 3 index of a state file: polyvertex particles at (x, y, surface elevation), every
    field an attribute, and eta, bed, speed and the velocity vector (ParaView and meshio open
    it)."""
    def item(name, dims):
        kind = "Int" if name == "vertex" or name in FIELDS and FIELDS[name][0] == np.int64 \
            else "Float"
        return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="8" Format="HDF">'
                f'{h5name}:/particles/{name}</DataItem>')
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', '<Domain>',
             '<Grid Name="particles" GridType="Uniform">',
             f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">',
             item("vertex", f"{n} 1"), '</Topology>',
             '<Geometry GeometryType="XYZ">', item("xyz", f"{n} 3"), '</Geometry>']
    lines += ['<Attribute Name="velocity" AttributeType="Vector" Center="Node">',
              item("velocity", f"{n} 3"), '</Attribute>']
    for name in [*FIELDS, *(k for k in PLOTTED if k != "velocity")]:
        lines += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">',
                  item(name, str(n)), '</Attribute>']
    lines += ['</Grid>', '</Domain>', '</Xdmf>', '']
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(lines))


def read_state(path):
    """(fields dict, attrs dict) of a file written by write_state, rows sorted by global id;
    the fields include `bed`, the bed under each particle (its surface elevation minus its
    depth)."""
    with h5py.File(path, "r") as f:
        g = f["particles"]
        fields = {k: g[k][...] for k in g if k not in ("vertex", "xyz", *PLOTTED)}
        if "xyz" in g and "depth" in fields:
            # the bed under each particle as the run saw it (well-balancing included)
            fields["bed"] = g["xyz"][:, 2] - fields["depth"]
        attrs = {k: v for k, v in f.attrs.items() if k != "crc32"}
    if "gid" in fields:
        order = np.argsort(fields["gid"], kind="stable")
        fields = {k: v[order] for k, v in fields.items()}
    return fields, attrs


def write_profile_csv(path, profile):
    """Columns of equal length as CSV with a header line."""
    names = list(profile)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, np.column_stack([profile[k] for k in names]), delimiter=",",
                   header=",".join(names), comments="", fmt="%.10g")


def write_json(path, obj):
    """A small JSON document, whole or not at all."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=1)
            f.write("\n")
