"""Multipliers from moments (private): the convex dual of the Coulomb-masked joint.

``f(lambda) = log Z(lambda) + lambda . m`` is convex on the normalizable domain, and its
minimizer is the maxent density with ``<T> = m`` (``T = (xn, xn^2, xt, xt^2, xn xt)``), or,
for the empirical ``m`` of data, the maximum-likelihood member (``f`` is the cross-entropy
of the data under ``p_lambda``). The domain is *closed* on one side: ``B(u) = lnn + lc u +
ltt u^2 = 0`` along a wedge direction is allowed when ``A(u) > 0`` there (the density then
decays only exponentially along that ray). So the family is not steep: for some ``m`` the
minimum of ``f`` lies on that boundary, where the gradient ``m - <T>`` does not vanish, and
no member has the moments ``m``.

:func:`solve_multipliers` therefore works in three stages:

1. damped Newton from the KL-closest of two closed-form starts (interior solutions);
2. continuation along ``m0 + tau (m - m0)`` when Newton stalls far from the solution;
3. a log-barrier path on the domain margin ``b(lambda) = min_{u in [0, slope]} B(u)``
   (``f - mu log b``, ``mu = 1e-1 .. 1e-13``): it converges to the minimum over the closed
   domain, interior or boundary. An interior limit is polished by Newton; a boundary limit
   is reported (``info["boundary"]``) or raised as :class:`NoMaxentSolution` with the
   moments the boundary member reaches.

The KKT conditions make the boundary case exact: at a boundary minimum,
``m - <T>_lambda = kappa grad b`` with ``kappa > 0`` and ``grad b = (0, 1, 0, u*^2, u*)``
(in the order ``ln, lnn, lt, ltt, lc``), tested in tests/test_joint_boundary.py.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math

import numpy as np

from ._angular import log_moments, suff_mean_cov
from ._jointdomain import PARAM_NAMES, domain_margin, in_domain
from ._multipliers import Multipliers
from .errors import NoMaxentSolution

__all__ = ["solve_multipliers", "check_attainable", "active_face", "face_text", "kkt_residual"]

_NAMES = ("<xn>", "<xn^2>", "<xt>", "<xt^2>", "<xn xt>")


def check_attainable(m, s):
    """Raise :class:`NoMaxentSolution` when no density on the wedge has the moments ``m``
    (necessary conditions: positive variances, the wedge's bounds, Cauchy-Schwarz)."""
    xn, xn2, xt, xt2, xnxt = m
    vals = dict(xn=xn, xn2=xn2, xt=xt, xt2=xt2, xnxt=xnxt, slope=s)
    problems = []
    if not (xn > 0 and xt > 0):
        problems.append("the means must be > 0")
    if not xn2 > xn * xn:
        problems.append(f"Var(xn) = {xn2 - xn * xn:.6g} must be > 0")
    if not xt2 > xt * xt:
        problems.append(f"Var(xt) = {xt2 - xt * xt:.6g} must be > 0")
    if not xt < s * xn:
        problems.append(f"<xt> = {xt:.6g} must be < slope*<xn> = {s * xn:.6g} "
                        "(xt <= slope xn pointwise; equality only on the edge)")
    if not xnxt > 0:
        problems.append("<xn xt> must be > 0")
    if not xt2 < s * xnxt:
        problems.append(f"<xt^2> = {xt2:.6g} must be < slope*<xn xt> = {s * xnxt:.6g}")
    if not xnxt < s * xn2:
        problems.append(f"<xn xt> = {xnxt:.6g} must be < slope*<xn^2> = {s * xn2:.6g}")
    if not xnxt * xnxt < xn2 * xt2:
        problems.append("Cauchy-Schwarz <xn xt>^2 < <xn^2><xt^2> fails")
    if problems:
        err = NoMaxentSolution(
            "coulomb_joint.from_moments: these moments are not attainable by any density on "
            "the wedge 0 <= xt <= slope*xn: " + "; ".join(problems) + f" (given {vals})",
            moments=vals)
        raise err


def _independent_start(m):
    """The uncorrelated half-line maxent marginals with the same means and variances."""
    from .marginal import maxent_marginal

    lam = np.zeros(5)
    for k, (i1, i2) in enumerate([(0, 1), (2, 3)]):
        mean, sq = m[i1], m[i2]
        s2 = min(max(sq / mean**2 - 1.0, 1e-3), 0.98)
        la, lb = maxent_marginal.solve_multipliers(s2)
        lam[2 * k], lam[2 * k + 1] = float(la) / mean, float(lb) / mean**2
    return lam


def _wedge_exponential_start(m, s):
    """``exp(-a xn - b xt)`` on the wedge with the target means (closed form:
    ``<xn> = 1/a + 1/(a + b s)``, ``<xt> = s/(a + b s)``), plus tiny quadratic terms."""
    mn, mt = m[0], m[2]
    c = s / mt                      # a + b s
    a = 1.0 / (mn - 1.0 / c) if mn > 1.0 / c else 2.0 / mn
    b = (c - a) / s
    eps = 1e-6 * a * a
    return np.array([a, eps, b, eps * (s * s + 1.0), 0.0])


def _newton(m, s, lam, cut, rtol, maxiter, gtol, nodes=None):
    """Damped Newton on ``log Z + lam . m`` inside the domain: (lam, converged, rel. gradient)."""
    def f_of(l):
        return float(log_moments((*l, s), 0, rtol, cut, nodes)[0]) + float(l @ m)

    f = f_of(lam)
    rel = np.inf
    for _ in range(maxiter):
        mean, cov = suff_mean_cov((*lam, s), rtol, cut, nodes)
        g = m - mean
        rel = float(np.max(np.abs(g) / np.maximum(np.abs(m), 1e-300)))
        if rel < gtol:
            return lam, True, rel
        d = np.sqrt(np.diag(cov))
        try:
            step = -np.linalg.solve(cov / np.outer(d, d), g / d) / d
        except np.linalg.LinAlgError:
            return lam, False, rel
        dec = -float(g @ step)
        t = 1.0
        while t > 1e-4:
            new = lam + t * step
            if in_domain(*new, s):
                fn = f_of(new)
                if fn <= f - 1e-4 * t * dec or dec < 1e-20:
                    break
            t *= 0.5
        else:
            return lam, False, rel   # stalled (against the domain boundary): let the caller continue
        lam, f = new, fn
    return lam, False, rel


def active_face(lam, s, rtol=1e-7):
    """``(u_active, P)``: the wedge directions where ``B`` vanishes at ``lam`` (on a grid of
    401 directions, ``B <= rtol A^2``), and an orthonormal basis ``P`` (5, k) of the
    multipliers that keep it vanishing there (orthogonal to every normal
    ``(0, 1, 0, u^2, u)``): the face of the domain that a boundary maximum lies on."""
    ln, lnn, lt, ltt, lc = (float(v) for v in lam)
    u = np.linspace(0.0, s, 401)
    B = lnn + u * (lc + ltt * u)
    A = ln + lt * u
    act = B <= rtol * np.maximum(np.abs(A), np.abs(A).max() * 1e-3) ** 2
    if not act.any():
        act[np.argmin(B)] = True
    # contiguous runs of active directions: a narrow run is one contact point of B = 0 (an
    # end of the wedge, or the vertex of a one-sided tangency: taken exactly); a wide run
    # (B = 0 on an interval: B = 0 identically) contributes its ends and middle
    idx = np.flatnonzero(act)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    pts = []
    for r in runs:
        if u[r[-1]] - u[r[0]] > 0.05 * s:
            pts += [u[r[0]], u[r[len(r) // 2]], u[r[-1]]]
        elif r[0] == 0:
            pts.append(0.0)
        elif r[-1] == u.size - 1:
            pts.append(float(s))
        else:
            v = -lc / (2.0 * ltt) if ltt > 0 else u[r[len(r) // 2]]
            pts.append(float(v) if u[r[0]] - s / 400 <= v <= u[r[-1]] + s / 400 else u[r[len(r) // 2]])
    ua = np.array(pts)
    N = np.zeros((ua.size, 5))
    N[:, 1], N[:, 3], N[:, 4] = 1.0, ua ** 2, ua
    sv, vt = np.linalg.svd(N, full_matrices=True)[1:]
    rank = int((sv > 1e-8 * sv[0]).sum())
    return ua, vt[rank:].T


def face_text(lam, s):
    """Words for the face of :func:`active_face` (for messages)."""
    ua, P = active_face(lam, s)
    if P.shape[1] == 2:
        return ("all quadratic terms vanish on the wedge: the wedge-exponential member "
                "exp(-ln xn - lt xt)")
    if ua.size > 1 and ua[-1] - ua[0] > 0.01 * s:
        return f"the quadratic form vanishes at both edges, xt/xn = {ua[0]:.4g} and {ua[-1]:.4g}"
    u = float(ua[ua.size // 2])
    if u == 0.0:
        return "the quadratic form vanishes along the xn axis (lnn = 0)"
    if u == s:
        return (f"the quadratic form vanishes along the Coulomb edge xt = {s:.4g} xn "
                f"(B(slope) = lnn + lc*slope + ltt*slope**2 = 0)")
    return (f"the quadratic form B(u) = lnn + lc*u + ltt*u**2 vanishes along xt/xn = "
            f"u* = {u:.4g} ({math.degrees(math.atan(u)):.3g} deg), tangentially")


#: barrier weights of stage 3 (the dual is O(1): a cross-entropy per contact)
_MUS = tuple(10.0 ** -k for k in range(1, 14))

# Stage 3 works in lifted coordinates x = (ln, lt, g00, g01, g11, c): by the Markov-Lukacs
# theorem a quadratic is >= 0 on [0, s] iff B(u) = [1 u] G [1 u]^T + c u (s - u) with
# G >= 0 (2x2) and c >= 0, so lambda = L x is a linear image of a product of cones, and
# -log det G - log c is a smooth convex barrier for all of its faces at once (one-sided
# tangency, either end of the wedge, and the corners where several meet).
_L = np.zeros((5, 6))
_L[0, 0] = 1.0          # ln
_L[1, 2] = 1.0          # lnn = g00
_L[2, 1] = 1.0          # lt
_L[3, 4] = 1.0          # ltt = g11 - c
_L[3, 5] = -1.0
_L[4, 3] = 2.0          # lc = 2 g01 + c s (the s entry is set per problem)


def _lift(lam, s):
    """A strictly feasible ``x`` with ``L x = lam`` when one exists (else ``None``)."""
    ln, lnn, lt, ltt, lc = (float(v) for v in lam)
    if not lnn > 0.0:
        return None
    # det G(c) = lnn (ltt + c) - (lc - c s)^2 / 4 is concave in c: take its maximum
    c = max((2.0 * lnn + s * lc) / (s * s), 1e-12 * (lnn + abs(lc) * s + abs(ltt) * s * s))
    g01 = 0.5 * (lc - c * s)
    g11 = ltt + c
    if not (g11 > 0.0 and lnn * g11 - g01 * g01 > 0.0):
        return None
    return np.array([ln, lt, lnn, g01, g11, c])


def _barrier(m, s, lam, cut, rtol, nodes):
    """Stage 3: minimise ``f(L x) - mu (log det G + log c)`` for decreasing ``mu``.
    Returns ``(lam, ok)`` (``ok``: the last stage ended with a small Newton decrement)."""
    L = _L.copy()
    L[4, 5] = s
    x = _lift(lam, s)
    if x is None:                      # a neutral strictly feasible start with lam's means
        e = 1e-3 * max(abs(float(lam[0])), abs(float(lam[2])), 1.0) ** 2
        x = np.array([float(lam[0]), float(lam[2]), e, 0.0, e, e])

    def phi(x):
        det = x[2] * x[4] - x[3] * x[3]
        if not (x[2] > 0.0 and det > 0.0 and x[5] > 0.0):
            return math.inf, None, None
        gi = np.array([x[4], -2.0 * x[3], x[2]]) / det          # d(log det)/d(g00, g01, g11)
        g = np.zeros(6)
        g[2:5] = -gi
        g[5] = -1.0 / x[5]
        H = np.zeros((6, 6))
        H[2:5, 2:5] = np.outer(gi, gi) - np.array([[0.0, 0.0, 1.0], [0.0, -2.0, 0.0],
                                                   [1.0, 0.0, 0.0]]) / det
        H[5, 5] = 1.0 / x[5] ** 2
        return -math.log(det) - math.log(x[5]), g, H

    def F(x, mu):
        p, _, _ = phi(x)
        if p == math.inf:
            return math.inf
        lam_x = L @ x
        v = float(log_moments((*lam_x, s), 0, rtol, cut, nodes)[0]) + float(lam_x @ m) + mu * p
        return v if v == v else math.inf

    ok = False
    for mu in _MUS:
        ok = False
        Fx = F(x, mu)
        for _ in range(60):
            lam_x = L @ x
            mean, cov = suff_mean_cov((*lam_x, s), rtol, cut, nodes)
            _, gp, Hp = phi(x)
            g = L.T @ (m - mean) + mu * gp
            H = L.T @ cov @ L + mu * Hp
            d = np.sqrt(np.abs(np.diag(H)))
            try:
                step = -np.linalg.solve(H / np.outer(d, d), g / d) / d
            except np.linalg.LinAlgError:
                break
            dec = -float(g @ step)
            if not dec > 1e-15:
                ok = True
                break
            t = 1.0
            while t > 1e-8:
                new = x + t * step
                Fn = F(new, mu)
                if Fn <= Fx - 1e-4 * t * dec:
                    break
                t *= 0.5
            else:
                # no descent left: converged if the decrement is at the rounding level of
                # f = log Z + lam . m (whose two terms cancel for sharply peaked members)
                lam_x = L @ x
                ok = dec < 1e-10 * (1.0 + abs(float(lam_x @ m)))
                break
            x, Fx = new, Fn
    return L @ x, ok


def kkt_residual(g, lam, s):
    """The KKT residual of a boundary point: ``|N kappa - g| / |g|`` for the dual gradient
    ``g = m - <T>`` and the least-squares ``kappa`` on the normals ``N`` of the active
    directions (:func:`active_face`); ``inf`` when some ``kappa < 0`` (the gradient points
    into the domain). 0 at a boundary minimum. The barrier's own convergence flag can miss
    a minimum when ``f`` cancels heavily (a member sharply peaked along its soft ray).
    (For a wide run of active directions, three representatives stand for the cone of
    normals, so the sign test there is approximate.)"""
    ua = active_face(lam, s)[0]
    ng = float(np.linalg.norm(g))
    if not ng > 0:
        return 0.0
    N = np.zeros((5, ua.size))
    N[1], N[3], N[4] = 1.0, ua ** 2, ua
    kappa = np.linalg.lstsq(N, g, rcond=None)[0]
    if kappa.min() < -1e-6 * np.abs(kappa).max():     # the gradient points into the domain:
        return math.inf                              # not a minimum
    return float(np.linalg.norm(N @ kappa - g)) / ng


def _moment_gaps(m, reached):
    rel = float(np.max(np.abs(m - reached) / np.abs(m)))
    big = max(1e-3 * rel, 1e-12) if rel == rel else 0.0
    gaps = [f"{k} = {a:.6g} (reached {b:.6g})" for k, a, b in zip(_NAMES, m, reached)
            if not abs(a - b) <= 0.1 * rel * abs(a) + big]
    return rel, "; ".join(gaps)


def solve_multipliers(m, slope, *, cut=None, rtol=1e-12, start=None, gtol=1e-11, nodes=None,
                      allow_boundary=False):
    """Multipliers ``(ln, lnn, lt, ltt, lc)`` whose wedge density has ``<T> = m``.

    Minimises the convex dual ``log Z(lambda) + lambda . m`` in the three stages of this
    module's docstring. ``cut = (c, 1, 0)`` restricts to ``xn >= c`` (a detection
    threshold). ``nodes``: the fixed angular rule of the whole-wedge integrals (``None``:
    automatic, see :func:`maxforce._angular.log_moments`; integrals beyond a cut are
    adaptive at ``rtol``).

    Returns ``(lam, info)`` with ``info["converged"]`` (moments matched to ``gtol``),
    ``info["boundary"]`` and, for a boundary minimum (only returned with
    ``allow_boundary=True``), ``info["direction"]`` (``u*``), ``info["reached"]`` (its
    moments) and ``info["gradient"]`` (the relative moment mismatch). Raises
    :class:`NoMaxentSolution` when the moments cannot be reached (with ``.moments``,
    ``.reached``, ``.multipliers``, ``.direction``).
    """
    m = np.asarray(m, dtype=float)
    s = float(slope)
    starts = [_independent_start(m), _wedge_exponential_start(m, s)]
    if start is not None:
        starts.insert(0, np.array(start, float))
    starts = [l for l in starts if in_domain(*l, s)]
    # f(lam) - f(lam*) = KL(p* || p_lam) >= 0: begin at the start closest in that sense
    fs = [float(log_moments((*l, s), 0, rtol, cut, nodes)[0]) + float(l @ m) for l in starts]
    lam0 = starts[int(np.argmin(fs))]
    lam, ok, rel = _newton(m, s, lam0, cut, rtol, 40, gtol, nodes)
    steps = 1
    if not ok:
        m0, _ = suff_mean_cov((*lam0, s), rtol, cut, nodes)
        lam, tau, dtau = lam0, 0.0, 0.25
        while tau < 1.0:
            nxt = min(1.0, tau + dtau)
            new, ok_, rel = _newton(m0 + nxt * (m - m0), s, lam, cut, rtol, 25,
                                    gtol if nxt == 1.0 else 1e-8, nodes)
            steps += 1
            if ok_:
                lam, tau, dtau = new, nxt, min(2.0 * dtau, 0.5)
            else:
                dtau *= 0.25
                if dtau < 1e-5 or steps > 400:
                    break
        ok = tau == 1.0
    if ok:
        return lam, {"newton_solves": steps, "gradient": rel, "converged": True,
                     "boundary": False}
    # stage 3 from the better (in f) of the stalled point and the start, strictly inside
    cand = [l for l in (lam, lam0) if domain_margin(l, s)[0] > 0.0]
    if not cand:
        cand = [lam0 + np.array([0.0, 1e-6, 0.0, 1e-6, 0.0]) * max(1.0, abs(lam0[0])) ** 2]
    fc = [float(log_moments((*l, s), 0, rtol, cut, nodes)[0]) + float(l @ m) for l in cand]
    lamb, ok_b = _barrier(m, s, cand[int(np.argmin(fc))], cut, rtol, nodes)
    pol, ok_p, rel_p = _newton(m, s, lamb, cut, rtol, 20, gtol, nodes)
    if ok_p:
        return pol, {"newton_solves": steps + 1, "gradient": rel_p, "converged": True,
                     "boundary": False}
    with np.errstate(all="ignore"):
        reached = suff_mean_cov((*lamb, s), rtol, cut, nodes)[0]
    b, u = domain_margin(lamb, s)
    ln, lnn, lt, ltt, lc = lamb
    rel, gaps = _moment_gaps(m, reached)
    on_face = b <= 1e-8 * (abs(ln) + abs(lt) * s) ** 2
    boundary = on_face and (ok_b or kkt_residual(m - reached, lamb, s) <= 1e-7)
    if boundary and allow_boundary:
        return lamb, {"newton_solves": steps + 1, "gradient": rel, "converged": False,
                      "boundary": True, "direction": u, "margin": b, "reached": reached}
    where = (f"The minimum of the convex dual (the closest member of the family: the "
             f"maximum-likelihood member for data with these moments) lies on the boundary "
             f"of the domain ({face_text(lamb, s)}), at multipliers "
             f"{np.round(lamb, 6).tolist()}: {gaps}. No member reaches the requested moments "
             f"(they are {rel:.3g} away, relative); fit_joint returns that boundary member "
             f"with boundary='warn' or 'allow'." if boundary else
             f"The solver did not converge (moments {rel:.3g} away, relative, at multipliers "
             f"{np.round(lamb, 6).tolist()}: {gaps}).")
    err = NoMaxentSolution(
        f"coulomb_joint.from_moments: no normalizable multipliers reach <T> = {m.tolist()} on "
        f"the wedge with slope={s:.6g}. " + where + " See docs/joint.md, 'Moments the "
        "family cannot attain'.", moments=m, reached=reached,
        multipliers=Multipliers(PARAM_NAMES[:5], lamb, who="NoMaxentSolution.multipliers"),
        direction=u if boundary else None, boundary=boundary)
    raise err
