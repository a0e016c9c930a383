"""Kernels against quadrature and finite differences."""
import math

import numpy as np
import pytest

from parsw.kernels.smoothing import CUBIC_SPLINE, WENDLAND_C2, kernel_dwdr, kernel_f, kernel_w

KINDS = [CUBIC_SPLINE, WENDLAND_C2]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("hsml", [0.3, 1.0, 2.7])
def test_normalised_1d(kind, hsml):
    # integral of W over the line = 1 (composite Simpson, fine enough for 1e-10)
    r = np.linspace(0, 2 * hsml, 20001)
    w = np.array([kernel_w(kind, 1, ri, hsml) for ri in r])
    integral = 2 * (r[1] - r[0]) / 3 * (w[0] + 4 * w[1:-1:2].sum() + 2 * w[2:-1:2].sum() + w[-1])
    assert integral == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("hsml", [0.3, 1.0, 2.7])
def test_normalised_2d(kind, hsml):
    # integral over the plane = 2 pi int_0^2l W r dr = 1
    r = np.linspace(0, 2 * hsml, 20001)
    w = np.array([kernel_w(kind, 2, ri, hsml) for ri in r]) * r * 2 * math.pi
    integral = (r[1] - r[0]) / 3 * (w[0] + 4 * w[1:-1:2].sum() + 2 * w[2:-1:2].sum() + w[-1])
    assert integral == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dim", [1, 2])
def test_gradient_is_derivative(kind, dim):
    hsml = 1.3
    eps = 1e-6
    for r in np.linspace(0.05, 2.55, 40):
        fd = (kernel_w(kind, dim, r + eps, hsml) - kernel_w(kind, dim, r - eps, hsml)) / (2 * eps)
        assert kernel_dwdr(kind, dim, r, hsml) == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dim", [1, 2])
def test_dw_dl_identity(kind, dim):
    # dW/dl = -(d W + r dW/dr) / l (physics.md section 2), checked by finite differences in l
    hsml, eps = 0.9, 1e-6
    for r in np.linspace(0.0, 1.75, 30):
        fd = (kernel_w(kind, dim, r, hsml + eps) - kernel_w(kind, dim, r, hsml - eps)) / (2 * eps)
        formula = -(dim * kernel_w(kind, dim, r, hsml) + r * kernel_dwdr(kind, dim, r, hsml)) / hsml
        assert formula == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_compact_support_and_continuity(kind):
    for dim in (1, 2):
        assert kernel_f(kind, dim, 2.0) == 0.0
        assert kernel_f(kind, dim, 2.5) == 0.0
        assert kernel_f(kind, dim, 2.0 - 1e-9) == pytest.approx(0.0, abs=1e-20)
    # cubic spline pieces meet at q = 1
    assert kernel_f(CUBIC_SPLINE, 2, 1 - 1e-12) == pytest.approx(kernel_f(CUBIC_SPLINE, 2, 1 + 1e-12))
