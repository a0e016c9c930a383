"""The MLS remap (kernels/mls.py) against brute force: linear fields are reproduced exactly on a
disordered cloud, in 1D and 2D, for circular and stretched kernels; collinear neighbours fall
back to the Shepard value."""
import numpy as np
import pytest

from parsw.kernels.anisotropic import inverse_metric
from parsw.kernels.mls import mls_points
from parsw.kernels.neighbours import make_grid
from parsw.kernels.smoothing import KERNEL_IDS, kernel_w


def remap(x, y, f, px, py, hsml, dim, metric=None, vol=None, depth=None):
    n = x.size
    vol = np.full(n, 0.01) if vol is None else vol
    depth = np.full(n, 1.0) if depth is None else depth
    aniso = metric is not None
    minv, amax = np.empty((n, 3)), np.ones(n)
    if aniso:
        inverse_metric(metric, minv, amax)
    cell = 2.0 * float((hsml * amax).max())
    g = make_grid(x, y, cell)
    out = np.zeros((px.size, f.shape[1]))
    s = np.zeros(px.size)
    used = np.zeros(px.size, np.int64)
    t = np.zeros((px.size, 3))
    mls_points(px, py, x, y, np.ascontiguousarray(f), vol, depth, hsml, minv, aniso,
               KERNEL_IDS["cubic_spline"], dim, 0.1, 1e-3, g, out, s, used, t)
    return out, s, used


@pytest.mark.parametrize("stretched", [False, True])
def test_linear_fields_are_reproduced_exactly_in_2d(stretched):
    rng = np.random.default_rng(3)
    g = np.arange(0.0, 2.0, 0.1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    x = X.ravel() + rng.uniform(-0.03, 0.03, X.size)
    y = Y.ravel() + rng.uniform(-0.03, 0.03, X.size)
    f = np.column_stack([2.0 + 0.3 * x - 0.7 * y, -1.0 + 4.0 * y, np.full(x.size, 5.0)])
    metric = None
    if stretched:
        a = 2.0            # axis ratio 4, rotated by 30 degrees, det 1
        c, s_ = np.cos(0.52), np.sin(0.52)
        R = np.array([[c, -s_], [s_, c]])
        M = R @ np.diag([a, 1 / a]) @ R.T
        metric = np.tile([M[0, 0], M[0, 1], M[1, 1]], (x.size, 1))
    px = rng.uniform(0.5, 1.5, 50)
    py = rng.uniform(0.5, 1.5, 50)
    out, s, used = remap(x, y, f, px, py, np.full(x.size, 0.13), 2, metric,
                         vol=rng.uniform(0.005, 0.02, x.size), depth=rng.uniform(0.5, 2.0, x.size))
    assert used.all()
    exact = np.column_stack([2.0 + 0.3 * px - 0.7 * py, -1.0 + 4.0 * py, np.full(px.size, 5.0)])
    assert np.max(np.abs(out - exact)) < 1e-12
    assert np.all(s > 0.2)


def test_shepard_sum_matches_brute_force_and_linear_1d():
    rng = np.random.default_rng(5)
    x = np.sort(rng.uniform(0.0, 10.0, 60))
    y = np.zeros_like(x)
    hsml = rng.uniform(0.3, 0.6, x.size)
    vol = rng.uniform(0.1, 0.2, x.size)
    depth = rng.uniform(0.5, 1.5, x.size)
    f = np.column_stack([1.0 - 0.25 * x])
    px = np.linspace(2.0, 8.0, 25)
    out, s, used = remap(x, y, f, px, np.zeros_like(px), hsml, 1, vol=vol, depth=depth)
    assert used.all()
    assert np.max(np.abs(out[:, 0] - (1.0 - 0.25 * px))) < 1e-12
    brute = [sum(vol[j] / depth[j] * kernel_w(0, 1, abs(p - x[j]), hsml[j]) for j in range(x.size))
             for p in px]
    assert np.max(np.abs(s - np.array(brute))) < 1e-13


def test_collinear_neighbours_fall_back_to_shepard():
    # 2D points on one line: the moment matrix is singular, the remap is the Shepard value
    x = np.arange(0.0, 2.0, 0.1)
    y = np.zeros_like(x)
    f = np.column_stack([x])
    out, s, used = remap(x, y, f, np.array([1.0]), np.array([0.05]), np.full(x.size, 0.13), 2)
    assert used[0] == 0
    assert out[0, 0] == pytest.approx(1.0, abs=1e-12)      # symmetric neighbours: mean = 1.0
