"""The exact solutions the validation tests compare with satisfy the shallow-water equations:
    h_t + (h u)_x + (h v)_y = 0,   u_t + u u_x + v u_y + g eta_x = 0,   v_t + u v_x + v v_y + g eta_y = 0
checked by central differences (step e: truncation ~e^2 |f'''|, round-off ~1e-16 |f| / e) at
points inside the wet region, for Thacker's planar surface (1D and 2D) and Ritter's dam break
(inside the rarefaction fan). A wrong sign or factor in a formula leaves an O(1) residual."""
import numpy as np
import pytest

from parsw.analytic import stoker, thacker

G = 9.81
E = 1e-4


def residuals(field, x, y, t, dim):
    """Max |residual| of the three equations, each over the size of its largest term."""
    def f(dx=0.0, dy=0.0, dt=0.0):
        eta, h, u, v = field(x + dx, y + dy, t + dt)
        return np.array([eta, h, u, v])

    d_t = (f(dt=E) - f(dt=-E)) / (2 * E)
    d_x = (f(dx=E) - f(dx=-E)) / (2 * E)
    d_y = (f(dy=E) - f(dy=-E)) / (2 * E) if dim == 2 else np.zeros_like(d_x)
    eta, h, u, v = f()
    cont = d_t[1] + h * d_x[2] + u * d_x[1] + h * d_y[3] + v * d_y[1]
    mx = d_t[2] + u * d_x[2] + v * d_y[2] + G * d_x[0]
    my = d_t[3] + u * d_x[3] + v * d_y[3] + G * d_y[0]
    scale_c = np.max(np.abs(d_t[1])) + np.max(np.abs(h * d_x[2]))
    scale_m = np.max(np.abs(G * d_x[0])) + np.max(np.abs(d_t[2]))
    return (np.max(np.abs(cont)) / scale_c, np.max(np.abs(mx)) / scale_m,
            np.max(np.abs(my)) / scale_m)


@pytest.mark.parametrize("dim", [1, 2])
def test_thacker_solves_the_shallow_water_equations(dim):
    center, R, z0, zeta = ([0.0] if dim == 1 else [0.0, 0.0]), 4.0, 0.5, 1.0
    rng = np.random.default_rng(1)
    x = rng.uniform(-2.0, 2.0, 200)
    y = rng.uniform(-2.0, 2.0, 200) if dim == 2 else np.zeros(200)
    period = 2 * np.pi * R / np.sqrt(2 * G * z0)

    def field(x, y, t):
        return thacker(x, y, t, center, R, z0, zeta, dim, G)

    for t in period * np.array([0.1, 0.37, 0.8]):
        wet = field(x, y, t)[1] > 0.05
        assert wet.sum() > 100
        rc, rx, ry = residuals(field, x[wet], y[wet], t, dim)
        assert max(rc, rx, ry) < 1e-6, (t, rc, rx, ry)     # truncation e^2


def test_thacker_fails_the_equations_when_a_formula_is_wrong():
    # the check itself can fail: Thacker's velocity with the wrong amplitude
    def wrong(x, y, t):
        eta, h, u, v = thacker(x, y, t, [0.0], 4.0, 0.5, 1.0, 1, G)
        return eta, h, 1.1 * u, v
    x = np.linspace(-2.0, 2.0, 100)
    assert max(residuals(wrong, x, np.zeros_like(x), 1.0, 1)) > 1e-2


def test_ritter_solves_the_shallow_water_equations_in_the_fan():
    h0, x_dam, t = 10.0, 1000.0, 30.0
    c0 = np.sqrt(G * h0)
    x = np.linspace(x_dam - 0.95 * c0 * t, x_dam + 1.9 * c0 * t, 300)   # inside the fan

    def field(x, y, t):
        h, u = stoker(x, t, x_dam, h0, 0.0, G)
        return h, h, u, np.zeros_like(x)

    rc, rx, _ = residuals(field, x, np.zeros_like(x), t, 1)
    assert max(rc, rx) < 1e-6, (rc, rx)
