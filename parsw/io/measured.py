"""Measured gauge records in the column format of the NTHMP benchmark files (e.g. ts2b.txt):
free-text header lines, a line of column names starting with `Time`, then rows of numbers."""
from pathlib import Path

import numpy as np


def read_gauge_table(path):
    """(names, t, values (n, n_gauges)) with names as in the header, suffixes like `_m` dropped
    and upper-cased (`g6_m` -> `G6`). Raises ValueError naming the file when no table is found."""
    path = Path(path)
    lines = path.read_text(errors="replace").splitlines()
    head = None
    for k, line in enumerate(lines):
        words = line.split()
        if words and words[0].lower() == "time":
            head = k
            break
    if head is None:
        raise ValueError(f"{path}: no header line starting with 'Time' (expected the format of ts2b.txt)")
    names = [w.split("_")[0].upper() for w in lines[head].split()[1:]]
    rows = [[float(v) for v in line.split()] for line in lines[head + 1:] if line.strip()]
    data = np.array(rows, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(names) + 1:
        raise ValueError(f"{path}: expected {len(names) + 1} columns (Time and {', '.join(names)}) in every row")
    return names, data[:, 0], data[:, 1:]
