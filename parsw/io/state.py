"""The particle state as an HDF5 file (gathered on rank 0) with its XDMF index, and profiles as
CSV."""
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path
from parsw.particles import FIELDS


def write_state(path, parts, t, step, case_text, bed=None):
    """All fields of the gathered particles with time, step and the case file's text, plus
    `xyz` (x, y, surface elevation: bed(x, y) + depth, bed 0 where None) and `vertex` for the
    XDMF index written beside it (final.xdmf)."""
    import h5py
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["time"] = t
            f.attrs["step"] = step
            f.attrs["case"] = case_text
            grp = f.create_group("particles")
            for name, (dtype, unit, meaning) in FIELDS.items():
                d = grp.create_dataset(name, data=np.asarray(parts[name], dtype=dtype))
                d.attrs["unit"] = unit
                d.attrs["meaning"] = meaning
            n = len(parts["gid"])
            b = 0.0 if bed is None else bed(parts["x"], parts["y"])
            grp.create_dataset("xyz", data=np.column_stack([parts["x"], parts["y"],
                                                           parts["depth"] + b]))
            grp.create_dataset("vertex", data=np.arange(n, dtype=np.int64))
    write_state_xdmf(Path(path).with_suffix(".xdmf"), Path(path).name, n)


def write_state_xdmf(path, h5name, n):
    """XDMF 3 index of a state file: polyvertex particles at (x, y, surface elevation), every
    field an attribute (ParaView and meshio open it)."""
    def item(name, dims):
        kind = "Int" if FIELDS.get(name, (np.int64,))[0] == np.int64 else "Float"
        return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="8" Format="HDF">'
                f'{h5name}:/particles/{name}</DataItem>')
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', '<Domain>',
             '<Grid Name="particles" GridType="Uniform">',
             f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">',
             item("vertex", f"{n} 1"), '</Topology>',
             '<Geometry GeometryType="XYZ">', item("xyz", f"{n} 3"), '</Geometry>']
    for name in FIELDS:
        lines += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">',
                  item(name, str(n)), '</Attribute>']
    lines += ['</Grid>', '</Domain>', '</Xdmf>', '']
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(lines))


def read_state(path):
    """(fields dict, attrs dict) of a file written by write_state."""
    import h5py
    with h5py.File(path, "r") as f:
        return ({k: f["particles"][k][...] for k in f["particles"] if k not in ("vertex", "xyz")},
                dict(f.attrs))


def write_profile_csv(path, profile):
    """Columns of equal length as CSV with a header line."""
    names = list(profile)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, np.column_stack([profile[k] for k in names]), delimiter=",",
                   header=",".join(names), comments="", fmt="%.10g")


def write_json(path, obj):
    """A small JSON document, whole or not at all."""
    import json
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=1)
            f.write("\n")
