"""The locally conservative remap (kernels/mls.remap_shares): every particle's volume and
momentum land on the admissible nodes of its support, exactly; none on an obstacle's node or
past a lattice end; along a periodic axis the shares wrap."""
import numpy as np
import pytest

from parsw.kernels.mls import remap_shares
from parsw.kernels.smoothing import CUBIC_SPLINE


def _run(x, y, vol, vx, vy, l, dim, nx, ny, dx, per_x=False, per_y=False, blocked=()):
    admit = (np.arange(nx * ny).reshape(nx, ny) + 1).astype(np.int64)
    for i, j in blocked:
        admit[i, j] = 0
    m, mx, my = np.zeros(nx * ny), np.zeros(nx * ny), np.zeros(nx * ny)
    remap_shares(x, y, vol, vx, vy, l, np.empty((0, 3)), False, CUBIC_SPLINE, dim, 0.0, 0.0, dx, dx,
                 nx, ny, per_x, per_y, admit, 0, 0, m, mx, my)
    return m.reshape(nx, ny), mx.reshape(nx, ny), my.reshape(nx, ny)


@pytest.mark.parametrize("dim", [1, 2])
def test_volume_and_momentum_land_on_the_nodes_exactly(dim):
    rng = np.random.default_rng(1)
    n = 60
    nx, ny = 40, (30 if dim == 2 else 1)
    x = rng.uniform(0.0, nx - 1, n)
    y = rng.uniform(0.0, ny - 1, n) if dim == 2 else np.zeros(n)
    vol, vx, vy = rng.uniform(0.5, 2.0, n), rng.normal(size=n), rng.normal(size=n)
    l = rng.uniform(0.8, 2.0, n)
    m, mx, my = _run(x, y, vol, vx, vy, l, dim, nx, ny, 1.0)
    assert m.sum() == pytest.approx(vol.sum(), rel=1e-14)          # walls: kept inside
    assert mx.sum() == pytest.approx((vol * vx).sum(), rel=1e-13, abs=1e-13)
    assert my.sum() == pytest.approx((vol * vy).sum(), rel=1e-13, abs=1e-13)
    assert (m >= 0).all()
    # each particle's share stays within its support
    one = _run(x[:1], y[:1], vol[:1], vx[:1], vy[:1], l[:1], dim, nx, ny, 1.0)[0]
    i, j = np.nonzero(one)
    assert np.all(np.hypot(i - x[0], j - y[0]) < 2 * l[0])


def test_an_obstacle_node_gets_nothing_and_the_volume_goes_to_its_neighbours():
    x, y = np.array([5.2]), np.array([5.1])
    m, _, _ = _run(x, y, np.ones(1), np.ones(1), np.zeros(1), np.full(1, 1.3), 2, 11, 11, 1.0,
                   blocked=[(5, 5)])
    assert m[5, 5] == 0.0 and m.sum() == pytest.approx(1.0, rel=1e-14)


def test_shares_wrap_along_a_periodic_axis():
    x, y = np.array([0.1]), np.array([4.0])
    m, _, _ = _run(x, y, np.ones(1), np.ones(1), np.zeros(1), np.full(1, 1.3), 2, 10, 9, 1.0,
                   per_x=True)
    assert m[9, 4] > 0.0                                   # across the seam
    assert m.sum() == pytest.approx(1.0, rel=1e-14)
    walled, _, _ = _run(x, y, np.ones(1), np.ones(1), np.zeros(1), np.full(1, 1.3), 2, 10, 9, 1.0)
    assert walled[9, 4] == 0.0 and walled.sum() == pytest.approx(1.0, rel=1e-14)
