"""The joint's private kernels against mpmath: the segment integral and the adaptive quadrature."""
import math

import mpmath as mp
import numpy as np
import pytest

from maxforce._adaptive import log_integrate
from maxforce._angular import gl_rule, wedge_rows
from maxforce._slices import log_seg0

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


# -------------------------------------------------------------------------------------
# the fast path: radial kernel without continued-fraction loops, fixed angular rule
# -------------------------------------------------------------------------------------
# (A, B) through both regimes of radial_moments: alpha = A/sqrt(2B) far below,
# just below and just above the switch at 2.5, deep in the near-exponential side, B = 0,
# and Gaussians centred far out (alpha << -1: the log_ndtr branch)
RADIAL_CASES = [
    (1.0, 0.5), (-3.0, 0.5), (-40.0, 1.0), (0.0, 2.0), (2.49 * math.sqrt(2 * 0.3), 0.3),
    (2.51 * math.sqrt(2 * 0.3), 0.3), (3.0, 0.5), (5.0, 0.1), (30.0, 1.0), (1.0, 1e-8),
    (2.0, 0.0), (1e3, 1e-3), (-1.2 * math.sqrt(2 * 4.0), 4.0), (10.0, 3.0),
    # eps = B/A^2 at the bounds of the Gauss-Laguerre rule lengths (alpha >= 2.5 side)
    (1.0, 0.004), (1.0, 0.01), (1.0, 0.02), (1.0, 0.04), (1.0, 0.0799), (1.0, 0.0041),
]


def _ref_radial(A, B, kmax):
    A, B = mp.mpf(A), mp.mpf(B)
    v = -A / (2 * B) if B > 0 else mp.mpf(0)
    pts = [0, v, mp.inf] if v > 0 else [0, mp.inf]
    I = [mp.quad(lambda x, k=k: x**k * mp.exp(-A * x - B * x * x), pts) for k in range(kmax + 1)]
    return float(mp.log(I[0])), [float(I[k] / I[0]) for k in range(kmax + 1)]


def test_radial_moments_against_mpmath():
    from maxforce._radial import radial_moments

    A = np.array([c[0] for c in RADIAL_CASES])
    B = np.array([c[1] for c in RADIAL_CASES])
    together = radial_moments(A, B, 5)
    for i, (a, b) in enumerate(RADIAL_CASES):
        rli, rm = _ref_radial(a, b, 5)
        # alone and together (elementwise: no element's regime may leak into another's)
        alone = radial_moments(np.array([a]), np.array([b]), 5)
        for li, m, j in (together + (i,), alone + (0,)):
            _check_radial(li[j], m[:, j], rli, rm, a, b)


def _check_radial(li, m, rli, rm, a, b):
    assert abs(li - rli) <= 4e-15 * max(1.0, abs(rli)), (a, b)
    for k in range(1, 6):
        # measured: <= 3e-14 up to k = 3 (the moments of order 2), 7e-13 at k = 5
        tol = 1e-13 if k <= 3 else 3e-12
        assert abs(m[k] - rm[k]) <= tol * rm[k], (a, b, k, m[k], rm[k])


def fixed_polar_moments(params, order, n, embedded=True):
    """``log J_ij`` of the parameter rows ``params`` (six floats or six arrays) by the
    compiled n-point angular rule (with the embedded estimate)."""
    P = np.column_stack(np.broadcast_arrays(*(np.asarray(v, dtype=float).ravel()
                                              for v in params)))
    return wedge_rows(P, int(order), *gl_rule(n, embedded))


def test_fixed_rule_converges_and_its_estimate_is_safe():
    ref = fixed_polar_moments((1.0, 0.5, 1.0, -0.3, 0.2, 1.5), 2, 256, embedded=False)[0][:, 0]
    errs = []
    for n in (4, 8, 16, 32):
        lj, est = fixed_polar_moments((1.0, 0.5, 1.0, -0.3, 0.2, 1.5), 2, n)
        err = np.max(np.abs(lj[:, 0] - ref))
        errs.append(err)
        assert err <= max(est[0], 1e-14)        # |Q_n - Q_n/2| bounds the error of Q_n
    assert errs[0] > 1e3 * errs[2] and errs[3] < 1e-13     # geometric convergence in n
    # vectorized over parameter rows = row by row
    P = [np.array([1.0, 30.0]), np.array([0.5, 1.0]), np.array([1.0, 30.0]),
         np.array([-0.3, 1.0]), np.array([0.2, 0.5]), np.array([1.5, 1.5])]
    lj, est = fixed_polar_moments(P, 1, 32)
    for r in range(2):
        lr, er = fixed_polar_moments(tuple(float(v[r]) for v in P), 1, 32)
        np.testing.assert_allclose(lj[:, r], lr[:, 0], rtol=1e-14, atol=1e-14)
        assert est[r] == pytest.approx(er[0], rel=1e-6, abs=1e-15)


# alpha swept across the regimes (Mills-ratio recursion below 2.5, Gauss-Laguerre above) at
# three scales of B: the worst relative error measured is 5e-14 at <x^4> (alpha ~ 2.4)
@pytest.mark.parametrize("B", [1e-6, 0.7, 1e4])
def test_radial_kernel_alpha_sweep(B):
    from maxforce._radial import radial_many

    al = np.array([-30.0, -3.0, -1.0 - 1e-12, -1.0, 0.0, 1.0, 2.0, 2.4, 2.5 - 1e-12, 2.5,
                   2.5 + 1e-12, 4.0, 20.0])
    A = al * math.sqrt(2 * B)
    li, m = radial_many(A, np.full(al.size, B), 4)
    for i in range(al.size):
        rli, rm = _ref_radial(A[i], B, 4)
        # log I_0 = log sigma + log R(alpha): rounding of the larger of the two parts
        assert abs(li[i] - rli) <= 4e-15 * max(1.0, abs(rli), 0.5 * abs(math.log(2 * B))), al[i]
        for k in range(1, 5):
            tol = 1e-13 if k <= 3 else 3e-13
            assert abs(m[k, i] - rm[k]) <= tol * rm[k], (al[i], k)


def test_compiled_kernels_equal_their_python_execution():
    """NUMBA_DISABLE_JIT=1 runs the kernels as Python (the documented debugging mode): the
    compiled code must give the same numbers to rounding."""
    import json
    import os
    import subprocess
    import sys

    P = [[1.0, 30.0, 0.5], [0.5, 1.0, 0.1], [1.0, 30.0, 1.0], [-0.3, 1.0, 0.1],
         [0.2, 0.5, -0.8], [1.5, 1.5, 0.5]]
    code = ("import json, sys, numpy as np; from maxforce._angular import gl_rule, wedge_rows; "
            "P = np.array(json.loads(sys.argv[1])).T.copy(); "
            "lj, est = wedge_rows(P, 2, *gl_rule(32, True)); "
            "print(json.dumps([lj.tolist(), est.tolist()]))")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(P)], env=env, check=True,
                         capture_output=True, text=True).stdout
    lj_py, est_py = (np.array(v) for v in json.loads(out))
    lj, est = fixed_polar_moments([np.array(v) for v in P], 2, 32)
    np.testing.assert_allclose(lj, lj_py, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(est, est_py, rtol=1e-6, atol=1e-15)
