"""Newton-Raphson depth solve against a brute-force fixed point and its convergence rate."""
import numpy as np
import pytest

from parsw.kernels.depth import solve_depth, sum_depth
from parsw.kernels.smoothing import CUBIC_SPLINE, WENDLAND_C2, kernel_dwdr, kernel_w

from .lattice import cells, circle, jittered


def brute_depth(i, x, y, vol, coef, dim, kind):
    """h_i with h = sum_j m_j W(r_ij, C h^(-1/d)) by bisection on the scalar equation."""
    r = np.hypot(x[i] - x, y[i] - y)

    def resid(h):
        l = coef * h ** (-1.0 / dim)
        return h - sum(m * kernel_w(kind, dim, rr, l) for m, rr in zip(vol, r))

    lo, hi = 1e-3, 50.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if resid(mid) > 0:
            hi = mid
        else:
            lo = mid
    h = 0.5 * (lo + hi)
    l = coef * h ** (-1.0 / dim)
    alpha = -sum(m * rr * kernel_dwdr(kind, dim, rr, l) for m, rr in zip(vol, r))
    return h, l, alpha


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
def test_matches_brute_force(dim, kind):
    x, y, vol, h0 = jittered(dim, depth=lambda x, y: 1.0 + 0.05 * x + 0.02 * y)
    l0 = 1.3
    coef = l0 * h0 ** (1.0 / dim)
    n = x.size
    depth, hsml, alpha = np.empty(n), np.empty(n), np.empty(n)
    guess = 0.5 * h0
    worst, nfail, nheld, _ = solve_depth(x, y, vol, coef, guess, n, kind, dim, 1e-14, 50, 100.0, 100.0,
                                      *circle(n),
                                      cells(x, y, 2.0), depth, hsml, alpha)
    assert nfail == 0 and nheld == 0
    assert worst <= 12
    for i in [0, n // 3, n // 2, n - 5]:
        hb, lb, ab = brute_depth(i, x, y, vol, coef[i], dim, kind)
        assert depth[i] == pytest.approx(hb, rel=1e-12)
        assert hsml[i] == pytest.approx(lb, rel=1e-12)
        assert alpha[i] == pytest.approx(ab, rel=1e-10)
    # converged: the summation with the solved l gives back h
    check = np.empty(n)
    sum_depth(x, y, vol, hsml, n, kind, dim, cells(x, y, 2 * hsml.max()), check)
    assert np.max(np.abs(check / depth - 1)) < 1e-13


def test_quadratic_convergence():
    # residuals fall quadratically from h = h_true / 2 (physics.md: 5e-1, 2e-2, 2e-6, 2e-14)
    x, y, vol, h0 = jittered(2, seed=5)
    coef = 1.3 * h0 ** 0.5
    n = x.size
    i = n // 2 + 7
    res = []
    for maxiter in range(1, 7):
        d, l, a = np.empty(n), np.empty(n), np.empty(n)
        solve_depth(x, y, vol, coef, 0.5 * h0, n, CUBIC_SPLINE, 2, 1e-300, maxiter, 100.0, 100.0, *circle(n),
                    cells(x, y, 2.0), d, l, a)
        hb = brute_depth(i, x, y, vol, coef[i], 2, CUBIC_SPLINE)[0]
        res.append(abs(d[i] - hb) / hb)
    # each error at most ~ C * previous^2 until round-off
    for e0, e1 in zip(res, res[1:]):
        if e0 > 1e-7:
            assert e1 < 10 * e0**2
    assert res[4] < 1e-13


def test_isolated_particle_and_cap():
    # two far-apart particles: each is isolated, h is its self term at the cap, no NaN
    x = np.array([0.0, 100.0])
    y = np.zeros(2)
    vol = np.array([2.0, 2.0])
    coef = np.array([1.3, 1.3])
    d, l, a = np.empty(2), np.empty(2), np.empty(2)
    worst, nfail, nheld, _ = solve_depth(x, y, vol, coef, np.array([1.0, 1.0]), 2, CUBIC_SPLINE, 1,
                                      1e-14, 50, 5.0, 5.0, *circle(2), cells(x, y, 10.0), d, l, a)
    assert nfail == 0
    assert np.all(l == 5.0)
    assert d == pytest.approx(2.0 * kernel_w(CUBIC_SPLINE, 1, 0.0, 5.0) * np.ones(2))
    assert np.all(np.isfinite(a)) and np.all(a > 0)


def test_wide_supports_grow_the_candidate_buffers():
    # l0 = 5 dx on a 30 x 30 lattice: ~300 candidates within 2 l, beyond the first buffer
    # (256): the buffers grow and the solve still matches brute force
    x, y, vol, h0 = jittered(2, n_side=30, depth=lambda x, y: 1.0 + 0.01 * x)
    coef = 5.0 * h0 ** 0.5
    n = x.size
    depth, hsml, alpha = np.empty(n), np.empty(n), np.empty(n)
    worst, nfail, nheld, _ = solve_depth(x, y, vol, coef, h0.copy(), n, CUBIC_SPLINE, 2, 1e-14, 50,
                                      100.0, 100.0, *circle(n), cells(x, y, 2.2 * 5.0 * 1.1),
                                      depth, hsml, alpha)
    assert nfail == 0 and nheld == 0
    i = n // 2 + 15                      # the middle of the lattice
    assert np.sum(np.hypot(x[i] - x, y[i] - y) < 2.04 * hsml[i]) > 256
    hb, lb, ab = brute_depth(i, x, y, vol, coef[i], 2, CUBIC_SPLINE)
    assert depth[i] == pytest.approx(hb, rel=1e-12)
    assert alpha[i] == pytest.approx(ab, rel=1e-10)


def test_the_floor_cuts_off_the_diverging_root_of_a_small_particle_on_a_large_one():
    """A particle with a 4x smaller volume (a shoreline node of the initial lattice) 0.5 mm from a
    lattice particle, in a 2D lattice of spacing 1 (l0 = 1.3, still depth 1): guessed deep, the
    unfloored solve finds the spurious root (l ~ r / 2, the depth diverging as r -> 0); with the
    floor at 0.1 l0 its depth is the plain summation at the floor, bounded by the floor."""
    g = np.arange(-4.0, 5.0)
    X, Y = np.meshgrid(g, g, indexing="ij")
    x = np.concatenate([[0.0005], X.ravel()])
    y = np.concatenate([[0.0], Y.ravel()])
    n = x.size
    vol = np.concatenate([[0.25], np.ones(n - 1)])
    l0 = 1.3
    h0 = np.concatenate([[0.25], np.ones(n - 1)])
    coef = l0 * h0 ** 0.5
    guess = np.concatenate([[50.0], np.ones(n - 1)])
    out = []
    for floor in (0.0, 0.13):
        depth, hsml, alpha = np.empty(n), np.empty(n), np.empty(n)
        _, nfail, _, _ = solve_depth(x, y, vol, coef, guess.copy(), 1, CUBIC_SPLINE, 2, 1e-14, 100,
                                     100.0, 100.0, *circle(n), cells(x, y, 3.0), depth, hsml,
                                     alpha, floor)
        assert nfail == 0
        out.append((depth[0], hsml[0]))
    (h_free, l_free), (h_floor, l_floor) = out
    assert h_free > 50.0 and l_free < 0.01                  # the spurious root
    assert l_floor == 0.13
    r = np.hypot(x - x[0], y - y[0])
    plain = sum(m * kernel_w(CUBIC_SPLINE, 2, rr, 0.13) for m, rr in zip(vol, r))
    assert h_floor == pytest.approx(plain, rel=1e-12)
    assert h_floor < 1e-3 * h_free                       # bounded by the floor


def test_cost_counts_the_kernel_terms_and_the_neighbours():
    # out_cost: [i, 1] the candidates collected for the final sums (every particle within 2 l;
    # from a warm start, none beyond 2 x 1.02 l); [i, 0] the terms summed, at least two sums
    # over them from a cold guess, exactly one checking sum from the converged depth
    x, y, vol, h0 = jittered(2, seed=7)
    coef = 1.3 * h0 ** 0.5
    n = x.size
    depth, hsml, alpha = np.empty(n), np.empty(n), np.empty(n)
    cost = np.zeros((n, 2), np.int64)
    solve_depth(x, y, vol, coef, 0.5 * h0, n, CUBIC_SPLINE, 2, 1e-14, 50, 100.0, 100.0, *circle(n),
                cells(x, y, 1.0), depth, hsml, alpha, out_cost=cost)
    r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    inside = (r < 2.0 * hsml[:, None]).sum(axis=1)
    assert np.all(cost[:, 1] >= inside)
    assert np.all(cost[:, 0] >= 2 * cost[:, 1])
    warm = np.zeros((n, 2), np.int64)
    solve_depth(x, y, vol, coef, depth.copy(), n, CUBIC_SPLINE, 2, 1e-14, 50, 100.0, 100.0,
                *circle(n), cells(x, y, 1.0), depth, hsml, alpha, out_cost=warm)
    outer = (r <= 2.0 * 1.02 * hsml[:, None]).sum(axis=1)
    assert np.all(warm[:, 1] >= inside) and np.all(warm[:, 1] <= outer)
    assert np.array_equal(warm[:, 0], warm[:, 1])        # one checking sum each
    assert warm[:, 0].sum() < cost[:, 0].sum()
