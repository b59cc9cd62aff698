"""The joint's private kernels against mpmath: the segment integral and the adaptive quadrature."""
import math

import mpmath as mp
import numpy as np
import pytest

from maxforce._wedge import log_integrate, log_seg0

mp.mp.dps = 40

# (a, b, L) through every branch: b>0 right/left/straddling the vertex, b<0 likewise,
# b=0 both signs, short monotone intervals, near-exponential and far-tail values.
SEG_CASES = [
    (1, 1, 1), (-5, 1, 10), (30, 0.5, 0.01), (1, 1e-8, 1), (1, 1e-8, 100), (-40, 1, 5),
    (-40, 1, 50), (3, -0.5, 2), (-3, -0.5, 2), (0.5, -2, 3), (-10, -2, 1), (1, -1e-8, 5),
    (100, 3, 0.5), (-100, 3, 0.5), (2, -3, 0.3), (0, 2, 3), (0, -2, 3), (5, 0, 2), (-5, 0, 2),
    (0, 0, 2), (1e-3, 1e-3, 1e-3), (50, 1e4, 1), (-50, 1e4, 1), (1e3, -1e2, 0.5), (-1e3, 1e-6, 1e-2),
    (10, 1e-12, 1e5), (0.3, 0.1, 0.99), (-0.3, 0.1, 0.99), (-300, -20, 2.0), (300, -20, 20.0),
]


def _ref_seg(a, b, L):
    a, b, L = mp.mpf(a), mp.mpf(b), mp.mpf(L)
    pts = [mp.mpf(0), L]
    if b != 0:
        v = -a / (2 * b)
        if 0 < v < L:
            pts.insert(1, v)
    return mp.log(mp.quad(lambda t: mp.exp(-a * t - b * t * t), pts))


@pytest.mark.parametrize("a,b,L", SEG_CASES)
def test_log_seg0_against_mpmath(a, b, L):
    ref = float(_ref_seg(a, b, L))
    got = float(log_seg0(a, b, L))
    # |error of log| = relative error of the integral
    assert abs(got - ref) <= 4e-15 * max(1.0, abs(ref)), (got, ref)


def test_log_seg0_broadcasts_and_zero_length():
    a = np.array([[1.0], [-2.0]])
    out = log_seg0(a, 0.5, np.array([0.0, 1.0, 2.0]))
    assert out.shape == (2, 3)
    assert np.all(np.isneginf(out[:, 0]))
    assert np.all(np.diff(out, axis=1) > 0)


def test_log_integrate_finds_a_narrow_peak():
    # a Gaussian of width 1e-5 somewhere inside [0, 1]: the grid alone would miss it
    c, w = 0.37123, 1e-5

    def f(x, pid):
        return (-0.5 * ((x - c) / w) ** 2)[None, :]
    out, ok = log_integrate(f, np.array([0.0]), np.array([1.0]), rtol=1e-13)
    assert ok
    # the integrand itself is only good to ~eps*c/w = 5e-12 (rounding of x - c)
    assert abs(out[0, 0] - math.log(w * math.sqrt(2 * math.pi))) < 5e-12


def test_log_integrate_many_problems_and_integrands():
    # int_0^h x^k e^{-x} for several h, k = 0, 1 (closed forms)
    h = np.array([0.1, 1.0, 7.0, 40.0])

    def f(x, pid):
        with np.errstate(divide="ignore"):
            return np.stack([-x, np.log(x) - x])
    out, ok = log_integrate(f, np.zeros_like(h), h, rtol=1e-13)
    assert ok
    ref0 = np.log(-np.expm1(-h))
    ref1 = np.log(1 - np.exp(-h) * (1 + h))
    np.testing.assert_allclose(out[0], ref0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out[1], ref1, rtol=0, atol=1e-12)
