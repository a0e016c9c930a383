"""Smoothing kernels W(r, l) with support radius 2l, q = r / l.

W = sigma_d f(q) / l^d, dW/dr = sigma_d f'(q) / l^(d+1), dW/dl = -(d W + r dW/dr) / l
(physics.md section 2; Monaghan & Lattanzio 1985 for the cubic spline, Wendland 1995 for C2).

Kernels are chosen by name in a case; inside compiled code they are the integer constants below.
"""
import math

from parsw.kernels import njit

CUBIC_SPLINE = 0
WENDLAND_C2 = 1
KERNEL_IDS = {"cubic_spline": CUBIC_SPLINE, "wendland_c2": WENDLAND_C2}
SUPPORT = 2.0  # support radius in units of l


@njit
def kernel_sigma(kind, dim):
    """Normalisation sigma_d: cubic 2/3 (1D), 10/(7 pi) (2D); Wendland C2 5/8 (1D), 7/(4 pi) (2D)."""
    if kind == CUBIC_SPLINE:
        return 2.0 / 3.0 if dim == 1 else 10.0 / (7.0 * math.pi)
    return 5.0 / 8.0 if dim == 1 else 7.0 / (4.0 * math.pi)


@njit
def kernel_f(kind, dim, q):
    """Shape f(q). Cubic: 1 - 1.5q^2 + 0.75q^3 (q<1), 0.25(2-q)^3 (q<2).
    Wendland C2: (1-q/2)^3 (1.5q+1) in 1D, (1-q/2)^4 (2q+1) in 2D; 0 for q >= 2."""
    if q >= 2.0:
        return 0.0
    if kind == CUBIC_SPLINE:
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q
        t = 2.0 - q
        return 0.25 * t * t * t
    t = 1.0 - 0.5 * q
    if dim == 1:
        return t * t * t * (1.5 * q + 1.0)
    return t * t * t * t * (2.0 * q + 1.0)


@njit
def kernel_df(kind, dim, q):
    """f'(q). Cubic: -3q + 2.25q^2 (q<1), -0.75(2-q)^2 (q<2).
    Wendland C2: -3q (1-q/2)^2 in 1D, -5q (1-q/2)^3 in 2D."""
    if q >= 2.0:
        return 0.0
    if kind == CUBIC_SPLINE:
        if q < 1.0:
            return -3.0 * q + 2.25 * q * q
        t = 2.0 - q
        return -0.75 * t * t
    t = 1.0 - 0.5 * q
    if dim == 1:
        return -3.0 * q * t * t
    return -5.0 * q * t * t * t


@njit
def kernel_f_df(kind, dim, q):
    """(f(q), f'(q)) together, for q < 2 (the caller has tested the support)."""
    if kind == CUBIC_SPLINE:
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
        t = 2.0 - q
        return 0.25 * t * t * t, -0.75 * t * t
    t = 1.0 - 0.5 * q
    if dim == 1:
        return t * t * t * (1.5 * q + 1.0), -3.0 * q * t * t
    return t * t * t * t * (2.0 * q + 1.0), -5.0 * q * t * t * t


@njit
def inv_pow_dim(x, dim):
    """x^(-1/d) without a pow: 1/x in 1D, 1/sqrt(x) in 2D."""
    return 1.0 / x if dim == 1 else 1.0 / math.sqrt(x)


@njit
def kernel_w(kind, dim, r, hsml):
    """W(r, l) = sigma_d f(r/l) / l^d."""
    return kernel_sigma(kind, dim) * kernel_f(kind, dim, r / hsml) / hsml**dim


@njit
def kernel_dwdr(kind, dim, r, hsml):
    """dW/dr = sigma_d f'(r/l) / l^(d+1)."""
    return kernel_sigma(kind, dim) * kernel_df(kind, dim, r / hsml) / hsml ** (dim + 1)
