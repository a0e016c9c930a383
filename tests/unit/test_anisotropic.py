"""Elliptic kernel: normalisation and gradient by quadrature and finite differences for rotated,
stretched shapes; the circular limit is the circular kernel bit for bit; shape evolution keeps
det M = 1 and the axis-ratio limit; the renormalised velocity gradient is exact for linear flow."""
import numpy as np
import pytest

from parsw.kernels.anisotropic import evolve_metric, inverse_metric, metric_distance
from parsw.kernels.depth import solve_depth
from parsw.kernels.momentum import accel_variational, accel_vila, renormalise
from parsw.kernels.smoothing import CUBIC_SPLINE, WENDLAND_C2, kernel_dwdr, kernel_w

from .lattice import cells, circle, jittered, sph, support

G = 9.81


def metric(ratio, angle):
    """M = R diag(ratio, 1/ratio) R^T: det 1, axis ratio sqrt(ratio)^2 / ... = ratio of eigenvalues."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s], [s, c]])
    M = R @ np.diag([ratio, 1.0 / ratio]) @ R.T
    return np.array([M[0, 0], M[0, 1], M[1, 1]])


def shape(n, ratio, angle):
    m = np.tile(metric(ratio, angle), (n, 1))
    minv, amax = np.empty((n, 3)), np.empty(n)
    inverse_metric(m, minv, amax)
    return m, minv, amax


def w_aniso(kind, dx, dy, l, minv):
    return kernel_w(kind, 2, metric_distance(dx, dy, *minv), l)


@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
@pytest.mark.parametrize("ratio,angle", [(1.0, 0.0), (3.0, 0.0), (4.0, 0.7), (2.5, -1.2)])
def test_normalised_and_gradient_by_quadrature(kind, ratio, angle):
    # int W dA = 1 and int grad W dA = 0, int x (x) grad W dA = -I (first moment), midpoint rule
    l = 0.8
    _, minv, amax = shape(1, ratio, angle)
    half = 2.0 * l * amax[0] * 1.01
    n = 801
    g = np.linspace(-half, half, n)
    d = g[1] - g[0]
    X, Y = np.meshgrid(g, g, indexing="ij")
    r = np.sqrt(X * X * minv[0, 0] + 2 * X * Y * minv[0, 1] + Y * Y * minv[0, 2])
    f = np.vectorize(lambda rr: kernel_w(kind, 2, rr, l))(r)
    assert f.sum() * d * d == pytest.approx(1.0, abs=2e-4)
    dwdr = np.vectorize(lambda rr: kernel_dwdr(kind, 2, rr, l) / rr if rr > 0 else 0.0)(r)
    gx = dwdr * (minv[0, 0] * X + minv[0, 1] * Y)
    gy = dwdr * (minv[0, 1] * X + minv[0, 2] * Y)
    # grad W against central finite differences of W at a few points inside the support
    for px, py in [(0.3 * l, 0.1 * l), (-0.5 * l, 0.9 * l), (l * amax[0], 0.0)]:
        e = 1e-6
        fd = ((w_aniso(kind, px + e, py, l, minv[0]) - w_aniso(kind, px - e, py, l, minv[0])) / (2 * e),
              (w_aniso(kind, px, py + e, l, minv[0]) - w_aniso(kind, px, py - e, l, minv[0])) / (2 * e))
        rr = metric_distance(px, py, *minv[0])
        gw = kernel_dwdr(kind, 2, rr, l) / rr
        an = (gw * (minv[0, 0] * px + minv[0, 1] * py), gw * (minv[0, 1] * px + minv[0, 2] * py))
        assert an == pytest.approx(fd, rel=1e-6, abs=1e-9)
    assert abs(gx.sum()) * d * d < 1e-10 and abs(gy.sum()) * d * d < 1e-10
    # sum x_b dW/dx_a = -delta_ab (integration by parts of int x grad W = -I int W)
    mom = np.array([[np.sum(X * gx), np.sum(X * gy)], [np.sum(Y * gx), np.sum(Y * gy)]]) * d * d
    assert mom == pytest.approx(-np.eye(2), abs=2e-3)


def solve(x, y, vol, coef, m, minv, amax, aniso):
    n = x.size
    d, l, a = np.full(n, 1.0), np.empty(n), np.empty(n)
    _, nfail, _, _ = solve_depth(x, y, vol, coef, d.copy(), n, CUBIC_SPLINE, 2, 1e-15, 100, 50.0, 50.0,
                              minv, amax, aniso, cells(x, y, 4.0), d, l, a)
    assert nfail == 0
    return d, l, a


def test_circular_limit_is_the_circular_kernel_exactly():
    x, y, vol, h0 = jittered(2, n_side=10, depth=lambda x, y: 1.0 + 0.1 * x)
    n = x.size
    coef = 1.3 * h0 ** 0.5
    _, minv, amax = shape(n, 1.0, 0.0)
    rng = np.random.default_rng(2)
    vx, vy = rng.normal(size=n), rng.normal(size=n)
    out = []
    for args in ((minv, amax, True), circle(n)):
        d, l, a = solve(x, y, vol, coef, None, *args)
        grid = cells(x, y, 4.0)
        sup = support(l, args[0] if args[2] else None)
        num = sph(CUBIC_SPLINE, 2, G, (1.0, 2.0, 0.01))
        ax, ay = np.empty(n), np.empty(n)
        accel_variational(x, y, vx, vy, vol, d, a, np.ones(x.size), sup, grid, num, n, ax, ay, np.empty(x.size))
        b = np.empty((n, 4))
        gr = np.empty((n, 4))
        renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, True, b, gr)
        bx, by = np.empty(n), np.empty(n)
        accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), sup, grid, num, n, np.ones(n, np.bool_), bx, by, np.empty(x.size))
        out.append(np.concatenate([d, l, a, ax, ay, b.ravel(), gr.ravel(), bx, by]))
    assert np.array_equal(out[0], out[1])


@pytest.mark.parametrize("ratio,angle", [(3.0, 0.4), (4.0, -1.0)])
def test_elliptic_depth_and_force_is_energy_gradient(ratio, angle):
    # lattice depth with the stretched kernel matches the circular one (both normalised), and the
    # variational force at fixed shape is -grad E / m by finite differences
    x, y, vol, h0 = jittered(2, n_side=14, jitter=0.0, depth=lambda x, y: 1.0 + 0.05 * x)
    n = x.size
    _, minv, amax = shape(n, ratio, angle)
    d, _, _ = solve(x, y, vol, 1.3 * h0 ** 0.5, None, minv, amax, True)
    inner = (x > 5) & (x < 9) & (y > 5) & (y < 9)
    assert np.allclose(d[inner], h0[inner], rtol=0.01)
    x, y, vol, h0 = jittered(2, n_side=12, depth=lambda x, y: 1.0 + 0.05 * x - 0.03 * y)
    n = x.size
    coef = 1.3 * h0 ** 0.5
    minv, amax = minv[:n], amax[:n]
    d, l, a = solve(x, y, vol, coef, None, minv, amax, True)
    ax, ay = np.empty(n), np.empty(n)
    accel_variational(x, y, np.zeros(n), np.zeros(n), vol, d, a, np.ones(x.size), support(l, minv), cells(x, y, 4.0),
                      sph(CUBIC_SPLINE, 2, G), n, ax, ay, np.empty(x.size))
    eps = 1e-6
    for k in [n // 2 + 3, 5, n - 14]:
        for axis, acc in ((0, ax), (1, ay)):
            e = []
            for s in (+1, -1):
                xx, yy = x.copy(), y.copy()
                (xx if axis == 0 else yy)[k] += s * eps
                dd, _, _ = solve(xx, yy, vol, coef, None, minv, amax, True)
                e.append(0.5 * G * np.sum(vol * dd))
            fd = -(e[0] - e[1]) / (2 * eps) / vol[k]
            assert acc[k] == pytest.approx(fd, rel=1e-5, abs=1e-6 * G)
    assert abs(np.sum(vol * ax)) < 1e-12 * np.sum(vol * np.abs(ax))


def test_velocity_gradient_exact_for_linear_flow():
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=3)
    n = x.size
    coef = 1.3 * h0 ** 0.5
    _, minv, amax = shape(n, 3.0, 0.5)
    d, l, a = solve(x, y, vol, coef, None, minv, amax, True)
    grid = cells(x, y, 4.0)
    b = np.empty((n, 4))
    Gt = np.array([[0.3, -1.1], [0.7, 0.2]])
    vx = Gt[0, 0] * x + Gt[0, 1] * y
    vy = Gt[1, 0] * x + Gt[1, 1] * y
    out = np.empty((n, 4))
    renormalise(x, y, vx, vy, vol, d, support(l, minv), grid, sph(CUBIC_SPLINE, 2), n, True, b, out)
    assert np.allclose(out, Gt.ravel(), rtol=1e-10, atol=1e-10)


def test_metric_evolution():
    # a uniform stretch F = I + dt G: det stays 1; a pure rotation leaves the circle a circle;
    # long stretching saturates at the axis-ratio limit with the eigenvector along the stretch
    m = np.tile([1.0, 0.0, 1.0], (3, 1))
    grad = np.array([[0.1, 0.0, 0.0, -0.1],      # stretch x, squeeze y (incompressible)
                     [0.0, -0.2, 0.2, 0.0],      # rotation
                     [0.0, 0.3, 0.0, 0.0]])      # shear
    evolve_metric(m, grad, 3, 0.01, 4.0)
    det = m[:, 0] * m[:, 2] - m[:, 1] ** 2
    assert np.allclose(det, 1.0, rtol=1e-14)
    assert m[0] == pytest.approx([1.002, 0.0, 1 / 1.002], rel=1e-5)
    assert m[1] == pytest.approx([1.0, 0.0, 1.0], abs=1e-4)        # rotation: second order only
    for _ in range(2000):
        evolve_metric(m, grad, 3, 0.01, 4.0)
    minv, amax = np.empty((3, 3)), np.empty(3)
    inverse_metric(m, minv, amax)
    assert amax[0] ** 2 == pytest.approx(4.0) and m[0, 0] == pytest.approx(4.0)
    assert amax[2] ** 2 == pytest.approx(4.0)
    assert np.allclose(m[:, 0] * m[:, 2] - m[:, 1] ** 2, 1.0, rtol=1e-12)


def test_limiter_keeps_the_stretch_direction_under_round_off():
    # a shape stretched along x with round-off off-diagonals: the limit must stay along x
    m = np.array([[5.0, 1e-17, 0.2], [0.2, -1e-17, 5.0], [5.0, 0.0, 0.2]])
    evolve_metric(m, np.zeros((3, 4)), 3, 0.0, 4.0)
    assert m[0] == pytest.approx([4.0, 0.0, 0.25], abs=1e-12)
    assert m[1] == pytest.approx([0.25, 0.0, 4.0], abs=1e-12)
    assert m[2] == pytest.approx([4.0, 0.0, 0.25], abs=1e-12)


@pytest.mark.parametrize("form", ["variational", "vila"])
def test_pair_search_over_mixed_ellipses_equals_all_pairs(form):
    # every particle with its own shape (ratio up to 4, any angle) and size, a third of them
    # ghosts: the box search with its pair rule finds exactly the interacting pairs that a search
    # over all pairs (boxes without bound) finds, so the forces agree to round-off
    x, y, vol, h0 = jittered(2, n_side=16, jitter=0.3, seed=7)
    n = x.size
    rng = np.random.default_rng(5)
    ratio = rng.uniform(1.0, 4.0, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(ang), np.sin(ang)
    lam = np.sqrt(ratio)                   # eigenvalues lam, 1/lam of M (det 1)
    m = np.column_stack([lam * c * c + s * s / lam, (lam - 1 / lam) * c * s, lam * s * s + c * c / lam])
    minv, amax = np.empty((n, 3)), np.empty(n)
    inverse_metric(m, minv, amax)
    l = 1.3 * rng.uniform(0.7, 1.4, n)
    d = 1.0 + 0.1 * rng.uniform(size=n)
    a = 2.0 * d
    vx, vy = rng.normal(size=n), rng.normal(size=n)
    n_owned = 2 * n // 3
    grid = cells(x, y, 1.5)
    num = sph(CUBIC_SPLINE, 2, G, (1.0, 0.5, 0.01))
    sup = support(l, minv)
    wide = sup._replace(bx=np.full(n, 1e9), by=np.full(n, 1e9))
    b = np.empty((n, 4))
    renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
    out = []
    for s_ in (sup, wide):
        ax, ay = np.empty(n), np.empty(n)
        if form == "variational":
            pairs = accel_variational(x, y, vx, vy, vol, d, a, np.ones(x.size), s_, grid, num, n_owned, ax, ay, np.empty(x.size))
        else:
            pairs = accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), s_, grid, num, n_owned, np.ones(n_owned, np.bool_), ax, ay, np.empty(x.size))
        out.append((pairs, ax[:n_owned], ay[:n_owned]))
    assert out[0][0] == out[1][0] > 5 * n
    scale = np.abs(out[1][1]).max()
    assert np.allclose(out[0][1], out[1][1], rtol=0, atol=1e-12 * scale)
    assert np.allclose(out[0][2], out[1][2], rtol=0, atol=1e-12 * scale)
