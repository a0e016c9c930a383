"""The eta form with pair mean depths (kernels/momentum.accel_eta_mean): exactly at rest for
still water over any bed; each pair's term is accel_eta's times h_ij / h_i (checked pair by pair
against numpy); on a flat bed it is the difference of the hydrostatic force g h^2 / 2."""
import numpy as np

from parsw.kernels.momentum import accel_eta, accel_eta_mean, renormalise
from parsw.kernels.smoothing import CUBIC_SPLINE, kernel_dwdr

from .lattice import cells, jittered, sph, support
from .test_momentum import G, bumpy, solve


def _cloud(seed, eta_of):
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=seed, depth=bumpy)
    n = x.size
    d, l, a = solve(x, y, vol, 1.3 * h0 ** 0.5, 2, CUBIC_SPLINE)
    sup, num, grid = support(l), sph(CUBIC_SPLINE, 2, G, (0.0, 0.0, 0.01)), cells(x, y, 4.0)
    b = np.empty((n, 4))
    z = np.zeros(n)
    renormalise(x, y, z, z, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
    return x, y, vol, d, l, eta_of(x, y, d), b, sup, num, grid, n


def _sweep(kernel, c):
    x, y, vol, d, l, eta, b, sup, num, grid, n = c
    ax, ay, rate = np.empty(n), np.empty(n), np.empty(n)
    z = np.zeros(n)
    kernel(x, y, z, z, vol, d, eta, b, np.ones(n), sup, grid, num, n, ax, ay, rate)
    return ax, ay


def test_still_water_over_any_bed_is_exactly_at_rest():
    c = _cloud(6, lambda x, y, d: np.full(x.size, 1.7))
    ax, ay = _sweep(accel_eta_mean, c)
    assert np.all(ax == 0.0) and np.all(ay == 0.0)


def test_each_pair_is_weighted_by_its_mean_depth():
    # a = -g B_i sum_j w_j (eta_j - eta_i) (h_i + h_j) / (2 h_i) grad_i W(x_ij, l_i), in numpy;
    # a wrong weight (h_j / h_i, 1, the mean over h_j) is off by O(0.1 - 1) on this cloud
    c = _cloud(8, lambda x, y, d: d + 0.2 * np.sin(x))
    x, y, vol, d, l, eta, b, sup, num, grid, n = c
    ax, ay = _sweep(accel_eta_mean, c)
    ref = np.zeros((n, 2))
    for i in range(n):
        dx, dy = x[i] - x, y[i] - y
        r = np.hypot(dx, dy)
        near = (r > 0) & (r < 2 * l[i])
        gw = np.array([kernel_dwdr(CUBIC_SPLINE, 2, rr, l[i]) for rr in r[near]]) / r[near]
        wgt = vol[near] / d[near] * (eta[near] - eta[i]) * (d[i] + d[near]) / (2 * d[i])
        s = np.array([np.sum(wgt * gw * dx[near]), np.sum(wgt * gw * dy[near])])
        ref[i] = -G * np.array([b[i, 0] * s[0] + b[i, 1] * s[1], b[i, 2] * s[0] + b[i, 3] * s[1]])
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(ax - ref[:, 0])) < 1e-12 * scale
    assert np.max(np.abs(ay - ref[:, 1])) < 1e-12 * scale
    ex, _ = _sweep(accel_eta, c)
    assert np.max(np.abs(ex - ax)) > 1e-3 * scale        # not the eta-gradient form
