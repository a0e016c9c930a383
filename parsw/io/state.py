"""The particle state as an HDF5 file (gathered on rank 0), and profiles as CSV."""
import numpy as np

from parsw.io.atomic import atomic_path
from parsw.particles import FIELDS


def write_state(path, parts, t, step, case_text):
    """All fields of the gathered particles with time, step and the case file's text."""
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


def read_state(path):
    """(fields dict, attrs dict) of a file written by write_state."""
    import h5py
    with h5py.File(path, "r") as f:
        return {k: f["particles"][k][...] for k in f["particles"]}, dict(f.attrs)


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
