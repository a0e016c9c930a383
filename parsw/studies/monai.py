"""Figures of a Monai valley run (cases/monai.toml): per gauge the first time the surface rose
above 5 mm and its peak; the inundation limit (the highest bed of a flood-map cell wetted deeper
than a threshold) and where.

    .venv/bin/python -m parsw.studies.monai OUT [--dem cases/data/okushiri_monai_bp7/Benchmark_2_Bathymetry.asc]
"""
import argparse
from pathlib import Path

import numpy as np

from parsw.bathymetry import read_dem
from parsw.io.raster import read_esri_ascii

DEM = Path(__file__).resolve().parents[2] / "cases/data/okushiri_monai_bp7/Benchmark_2_Bathymetry.asc"


def figures(out, dem=DEM, rise=0.005, wet=(0.001, 0.005)):
    """dict: gauges {name: (first time eta > rise, peak, time of peak)}, limits {threshold:
    (bed, x, y)} from OUT/gauges.csv and OUT/flood_max_depth.asc."""
    out = Path(out)
    g = np.genfromtxt(out / "gauges.csv", delimiter=",", names=True)
    t = g["time"]
    gauges = {}
    for name in g.dtype.names:
        if name.endswith("_eta"):
            e = g[name]
            k = np.flatnonzero(e > rise)
            gauges[name[:-4]] = (float(t[k[0]]) if k.size else None, float(e.max()),
                                 float(t[e.argmax()]))
    d, x0, y0, cell = read_esri_ascii(out / "flood_max_depth.asc")
    bed = read_dem(dem)
    nx, ny = d.shape
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * cell, y0 + (np.arange(ny) + 0.5) * cell,
                       indexing="ij")
    b = bed.value(X.ravel(), Y.ravel()).reshape(X.shape)
    limits = {}
    for thr in wet:
        land = np.isfinite(d) & (d > thr) & (b > 0)
        if land.any():
            i = int(np.argmax(np.where(land, b, -np.inf)))
            limits[thr] = (float(b.ravel()[i]), float(X.ravel()[i]), float(Y.ravel()[i]))
    return dict(gauges=gauges, limits=limits)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="the run's output folder")
    ap.add_argument("--dem", default=str(DEM))
    args = ap.parse_args(argv)
    f = figures(args.out, args.dem)
    for name, (first, peak, tp) in f["gauges"].items():
        print(f"{name}: eta first above 5 mm at t = {first:.2f} s; peak {1000 * peak:.1f} mm at "
              f"t = {tp:.2f} s" if first is not None else f"{name}: never above 5 mm")
    for thr, (b, x, y) in f["limits"].items():
        print(f"inundation limit (highest bed wetted deeper than {1000 * thr:g} mm): "
              f"{1000 * b:.1f} mm at x = {x:.3f}, y = {y:.3f} m")


if __name__ == "__main__":
    main()
