r"""The source paper's quantitative claims, each a function of force snapshots at pressures
(the first layer of :mod:`maxforce.paper`; the protocol that produces the snapshots and the
verdicts on them are :mod:`maxforce.paper.protocol`).

V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source file carries no arXiv id). Equation and figure
names below are the paper's.

Every function takes any sequence of :class:`~maxforce.Contacts` snapshots (or a
simulation ``Run`` / ``Ensemble``, whose snapshots are used), groups them by pressure
(``Contacts.pressure``, or ``pressures=``), pools each group and returns a small result
with a readable ``str`` and ``to_dict()``:

* :func:`multipliers_vs_pressure` — the marginal multipliers ``(la, lb)`` of Eq. (Pnew),
  normal and tangential, with standard errors (the paper: the normal pdf loses its
  maximum at low P, the tangential goes to ``(0.97, 0.01)``);
* :func:`correlation_vs_pressure` — ``<xn xt>`` (the paper: never 1) and ``lc`` of Eq.
  (P2,a) from the joint fit (the paper: weak in P but clearly nonzero), with intervals;
* :func:`origin_density_exponent` — ``P2(0, 0; P)`` of the fitted joint in force units
  and the exponent of a power law in P (the paper: ``1/P^2``), with whether ``-2`` is
  inside its interval;
* :func:`coulomb_gap_vs_pressure` — the density of ``Y = Ft - mu Fn`` (Eq. Py, Fig.
  probslip) near ``Y = 0^-``, measured and predicted by the fitted joint, and the mass
  within a band below 0 (the pile-up statistic) against P;
* :func:`slip_count_divergence` — ``N_s(P)`` of Eq. (defNs) (Fig. result) averaged over
  independent decompression legs with a band, with a power law and a logarithm fitted to
  it and compared.

Pooling: snapshots whose pressures agree within ``rtol`` form one group; each snapshot's
forces are rescaled by ``P_group / P_snapshot`` (both components by one factor, so the
Coulomb cone is kept) before pooling. Standard errors are those of the pooled
maximum-likelihood fit (contacts taken as independent); with two or more snapshots in a
group the snapshot-to-snapshot standard error is reported beside them (``ens_se``),
which also carries the correlations between contacts of one packing.

``PAPER_TABLE`` (from :mod:`maxforce.paper.numbers`) holds the paper's fitted multipliers
(Figs. comsim1, comsim2, low).
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy import optimize, special, stats

from ..errors import FitError, MaxforceError
from ..fitting import fit_marginal
from ..joint import coulomb_joint
from ..jointfit import fit_joint
from . import criteria
from .numbers import PAPER_TABLE

__all__ = [
    "PAPER_TABLE",
    "ClaimError",
    "PressureGroup",
    "group_by_pressure",
    "MultiplierRow",
    "MultiplierTable",
    "multipliers_vs_pressure",
    "CorrelationRow",
    "CorrelationTable",
    "correlation_vs_pressure",
    "OriginDensity",
    "origin_density_exponent",
    "GapRow",
    "GapTable",
    "coulomb_gap_vs_pressure",
    "SlipLaw",
    "SlipDivergence",
    "slip_count_divergence",
    "slip_growth",
    "paper_comparison",
]

_Z95 = float(special.ndtri(0.975))


class ClaimError(MaxforceError, ValueError):
    """A claim cannot be evaluated on the data given (too few pressures, legs, contacts...).

    Attributes
    ----------
    claim : str
        The function that could not evaluate it.
    values : dict
        The numbers that made it impossible (counts, pressures).
    """

    def __init__(self, message: str, *, claim: str, **values):
        super().__init__(message)
        self.claim = claim
        self.values = values


# --------------------------------------------------------------------------- results
from .._plain import plain as _plain  # noqa: E402  (the one JSON-ready conversion)


class _Result:
    def to_dict(self) -> dict:
        """Plain Python (JSON-ready: NaN and inf become ``None``)."""
        return _plain(self)


def _pm(v, e, fmt="{: .3f}"):
    if v is None or not math.isfinite(v):
        return "      -      "
    s = fmt.format(v)
    return s + (f" ± {e:.2g}" if e is not None and math.isfinite(e) else "")


# --------------------------------------------------------------------------- grouping
@dataclass(frozen=True)
class PressureGroup:
    """Snapshots at one pressure, pooled: forces rescaled to ``pressure``, walls and
    ``fn <= 0`` contacts left out (counted in ``n_dropped``)."""

    pressure: float
    fn: np.ndarray
    ft: np.ndarray
    mu: float | None
    parts: tuple = ()  # per snapshot: (fn, ft), rescaled
    n_dropped: int = 0

    @property
    def n_snapshots(self) -> int:
        return len(self.parts)


def _snapshots(data) -> list:
    if hasattr(data, "runs"):
        return [s for r in data.runs for s in r.snapshots]
    if hasattr(data, "snapshots") and not callable(data.snapshots):
        return list(data.snapshots)
    if hasattr(data, "fn"):
        return [data]
    return list(data)


def group_by_pressure(snapshots, *, pressures: Sequence[float] | None = None, mu: float | None = None,
                      rtol: float = 0.05) -> list[PressureGroup]:
    """Group snapshots by pressure and pool each group.

    Parameters
    ----------
    snapshots : sequence of Contacts, or a Run / Ensemble
    pressures : sequence of float, optional
        One per snapshot; default each snapshot's ``pressure``.
    mu : float, optional
        Friction coefficient; default each snapshot's ``mu``.
    rtol : float
        Snapshots whose pressures are within ``rtol`` (relative) of a group's first member
        join that group.

    Returns
    -------
    list of PressureGroup
        In decreasing pressure.
    """
    snaps = _snapshots(snapshots)
    if not snaps:
        raise ClaimError("no snapshots given", claim="group_by_pressure", n=0)
    if pressures is None:
        pressures = [s.pressure for s in snaps]
    elif len(pressures) != len(snaps):
        raise ClaimError(f"{len(pressures)} pressures for {len(snaps)} snapshots; give one per snapshot",
                         claim="group_by_pressure", n_pressures=len(pressures), n_snapshots=len(snaps))
    for k, p in enumerate(pressures):
        if p is None or not (math.isfinite(p) and p > 0):
            raise ClaimError(f"snapshot {k} has pressure {p!r}; every snapshot needs a positive "
                             "pressure (Contacts.pressure, or pass pressures=)",
                             claim="group_by_pressure", index=k, pressure=p)
    # the one clustering rule, shared with ``maxforce fit``'s grouping (imported here: grouping
    # reads this package's numbers, so a module-level import would load it half-made)
    from ..grouping import cluster_pressures

    groups = []
    for ks in cluster_pressures(pressures, rtol):
        pg = float(np.mean([pressures[k] for k in ks]))
        parts, dropped, mus = [], 0, set()
        for k in ks:
            c = snaps[k]
            keep = c.statistics_mask(strict=True)  # walls out, fn > 0 (the joint's wedge)
            dropped += int(keep.size - np.count_nonzero(keep))
            f = pg / pressures[k]
            parts.append((c.fn[keep] * f, c.ft[keep] * f))
            m = mu if mu is not None else c.mu
            if m is not None:
                mus.add(float(m))
        if len(mus) > 1:
            raise ClaimError(f"snapshots at P = {pg:.4g} have different mu {sorted(mus)}; pass mu=",
                             claim="group_by_pressure", pressure=pg, mu=sorted(mus))
        fn = np.concatenate([p[0] for p in parts])
        ft = np.concatenate([p[1] for p in parts])
        groups.append(PressureGroup(pg, fn, ft, mus.pop() if mus else None, tuple(parts), dropped))
    return groups


def _need_mu(g: PressureGroup, claim: str) -> float:
    if g.mu is None:
        raise ClaimError(f"{claim}: the friction coefficient of the snapshots at P = {g.pressure:.4g} "
                         "is unknown; pass mu=", claim=claim, pressure=g.pressure)
    return g.mu


def _ens_se(values) -> float:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    return float(v.std(ddof=1) / math.sqrt(v.size)) if v.size >= 2 else math.nan


# --------------------------------------------------------------------------- 1. multipliers
@dataclass(frozen=True)
class MultiplierRow(_Result):
    """Fitted ``(la, lb)`` of one force component at one pressure (``nan`` and ``reason``
    when no maxent marginal fits: e.g. CV >= 1, the ``cv`` is given)."""

    pressure: float
    component: str
    la: float
    lb: float
    la_se: float
    lb_se: float
    la_ens_se: float
    lb_ens_se: float
    n: int
    n_snapshots: int
    cv: float
    has_maximum: bool | None  # the pdf has an interior maximum (la < 0, lb > 0)
    reason: str | None = None


@dataclass(frozen=True)
class MultiplierTable(_Result):
    """The marginal multipliers against pressure (Eq. Pnew), both components."""

    rows: tuple

    def get(self, pressure: float, component: str) -> MultiplierRow:
        """The row nearest ``pressure`` (relative) for ``component`` ("normal"/"tangential")."""
        cand = [r for r in self.rows if r.component == component]
        return min(cand, key=lambda r: abs(math.log(r.pressure / pressure)))

    def at(self, pressure: float, component: str, rtol: float = 0.05) -> MultiplierRow | None:
        """The row of ``component`` measured within ``rtol`` (relative) of ``pressure``, or
        ``None``: how the paper's table is matched to a measurement."""
        if not any(r.component == component for r in self.rows):
            return None
        r = self.get(pressure, component)
        return r if abs(r.pressure / pressure - 1) <= rtol else None

    def __str__(self):
        out = ["marginal multipliers vs pressure (Eq. Pnew); ± pooled MLE s.e. [snapshot s.e.]",
               f"{'P':>8} {'comp':>10} {'la':>16} {'lb':>16} {'n':>7} {'CV':>6}  max?"]
        for r in self.rows:
            if r.reason:
                out.append(f"{r.pressure:8.4g} {r.component:>10}   no maxent marginal: {r.reason}")
                continue
            ens = "" if math.isnan(r.la_ens_se) else f"  [{r.la_ens_se:.2g}, {r.lb_ens_se:.2g}]"
            out.append(f"{r.pressure:8.4g} {r.component:>10} {_pm(r.la, r.la_se):>16} "
                       f"{_pm(r.lb, r.lb_se):>16} {r.n:7d} {r.cv:6.3f}  "
                       f"{'yes' if r.has_maximum else 'no'}{ens}")
        return "\n".join(out)


def _fit_row(p, comp, x, parts, threshold, nsnap):
    n = int(x.size)
    cv = float(x.std() / x.mean()) if n and x.mean() > 0 else math.nan
    try:
        f = fit_marginal(x, threshold=threshold)
    except FitError as e:
        return MultiplierRow(p, comp, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                             n, nsnap, e.values.get("cv", cv), None, reason=str(e).split(";")[0])
    las, lbs = [], []
    if nsnap >= 2:
        for y in parts:
            try:
                g = fit_marginal(y, threshold=threshold)
                las.append(g.la)
                lbs.append(g.lb)
            except FitError:
                pass
    return MultiplierRow(p, comp, f.la, f.lb, float(f.stderr[0]), float(f.stderr[1]),
                         _ens_se(las), _ens_se(lbs), f.n, nsnap, cv, bool(f.la < 0 < f.lb))


def multipliers_vs_pressure(snapshots, *, threshold: float | None = None, threshold_t: float | None = None,
                            pressures=None, rtol: float = 0.05) -> MultiplierTable:
    """Maximum-likelihood ``(la, lb)`` of Eq. (Pnew) for ``Fn`` and ``Ft`` at each pressure.

    Parameters
    ----------
    snapshots : sequence of Contacts, or a Run / Ensemble
    threshold, threshold_t : float, optional
        Detection thresholds (force units, after rescaling to the group pressure) for the
        normal and the tangential fit (:func:`~maxforce.fit_marginal`).
    pressures, rtol
        See :func:`group_by_pressure`.

    Returns
    -------
    MultiplierTable
        Where no maxent marginal exists (coefficient of variation >= 1, e.g. the
        tangential forces at low pressure) the row carries ``nan``, the CV and the reason
        instead of failing the whole table.
    """
    rows = []
    for g in group_by_pressure(snapshots, pressures=pressures, rtol=rtol):
        rows.append(_fit_row(g.pressure, "normal", g.fn, [p[0] for p in g.parts], threshold, g.n_snapshots))
        rows.append(_fit_row(g.pressure, "tangential", g.ft, [p[1] for p in g.parts], threshold_t,
                             g.n_snapshots))
    return MultiplierTable(tuple(rows))


# --------------------------------------------------------------------------- 2. correlation
def _corr(fn, ft):
    """``<xn xt> = <fn ft>/(<fn><ft>)`` and its standard error (influence function)."""
    mn, mt = fn.mean(), ft.mean()
    r = float(np.mean(fn * ft) / (mn * mt))
    infl = fn * ft / (mn * mt) - r * fn / mn - r * ft / mt
    return r, float(infl.std(ddof=1) / math.sqrt(fn.size))


@dataclass(frozen=True)
class CorrelationRow(_Result):
    """``<xn xt>`` (sample, with s.e.) and the joint fit's ``lc`` at one pressure; ``lo``/``hi``
    are 95% intervals; ``lc_paper`` is the paper's approximation (Eq. lmcorr, solved form;
    ``nan`` where its root is imaginary). When the joint's likelihood maximum lies on the
    domain boundary (``on_boundary``) the standard errors are those of the face, which can
    fix ``lc``: ``lc_nonzero`` is then ``None`` (no statement).

    The fixed criteria's numbers (:mod:`maxforce.paper.registry`): ``xnxt_wedge = <xn^2>``
    (``1 + CV_n^2``, the wedge's own ``<xn xt>``) and ``excess = <xn xt> - <xn^2>`` with its
    pooled and snapshot-to-snapshot s.e.; ``lc`` per snapshot (``lc_ens_mean`` ± ``lc_ens_se``
    over ``lc_legs`` snapshots); the likelihood ratio ``lc_lr`` of ``lc = 0``, its bootstrap
    ``lc_p`` over ``lc_replicates`` draws (0: not run) and Wilks' ``lc_p_wilks`` beside it."""

    pressure: float
    n: int
    xnxt: float
    xnxt_se: float
    xnxt_lo: float
    xnxt_hi: float
    xnxt_ens_se: float
    lc: float
    lc_se: float
    lc_lo: float
    lc_hi: float
    lc_paper: float
    on_boundary: bool
    one_excluded: bool  # 1 is outside the 95% interval of <xn xt>
    lc_nonzero: bool | None  # 0 is outside the 95% interval of lc (None: fit on the boundary)
    xnxt_wedge: float = math.nan     # <xn^2> = 1 + CV_n^2: <xn xt> of the wedge alone
    excess: float = math.nan         # <xn xt> - <xn^2> (criteria.wedge_excess)
    excess_se: float = math.nan
    excess_ens_se: float = math.nan
    lc_ens_mean: float = math.nan    # lc fitted per snapshot: mean and its s.e. over snapshots
    lc_ens_se: float = math.nan
    lc_legs: int = 0
    lc_lr: float = math.nan          # 2 (ll - ll(lc = 0)) (criteria.lc_lr_test)
    lc_p: float = math.nan           # its parametric-bootstrap p-value
    lc_p_wilks: float = math.nan     # chi-square(1), beside it (not valid on a boundary)
    lc_replicates: int = 0
    lc_null_on_boundary: bool | None = None


@dataclass(frozen=True)
class CorrelationTable(_Result):
    """``<xn xt>`` and ``lc`` against pressure (Eqs. DlnZc, P2,a)."""

    rows: tuple
    joint_fits: tuple = field(default=(), repr=False, compare=False, metadata={"to_dict": False})
    part_fits: tuple = field(default=(), repr=False, compare=False, metadata={"to_dict": False})

    def __str__(self):
        out = ["correlation vs pressure: <xn xt> (never 1?) and lc of Eq. (P2,a) (nonzero?), 95% intervals",
               f"{'P':>8} {'<xn xt>':>18} {'1 out':>5} {'lc':>18} {'0 out':>5} {'lc Eq.lmcorr':>12}"]
        for r in self.rows:
            b = " (on the domain boundary: no statement on lc)" if r.on_boundary else ""
            out.append(f"{r.pressure:8.4g} {_pm(r.xnxt, r.xnxt_se):>18} {str(r.one_excluded):>5} "
                       f"{_pm(r.lc, r.lc_se):>18} {'-' if r.lc_nonzero is None else str(r.lc_nonzero):>5} "
                       f"{r.lc_paper:12.3f}{b}")
        out.append("beyond the wedge: <xn xt> - <xn^2> (0 if Ft/Fn is independent of Fn); lc = 0 by a "
                   "bootstrap likelihood ratio")
        for r in self.rows:
            ens = "" if math.isnan(r.excess_ens_se) else f" [{r.excess_ens_se:.2g}]"
            lr = (f"LR {r.lc_lr:.3g}, p = {r.lc_p:.3g} ({r.lc_replicates} replicates)" if r.lc_replicates
                  else "no LR test")
            out.append(f"{r.pressure:8.4g} {_pm(r.excess, r.excess_se):>18}{ens}   {lr}")
        return "\n".join(out)


def _joint(g: PressureGroup, claim: str, threshold=None):
    mu = _need_mu(g, claim)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # boundary: recorded on the row
        return fit_joint(g.fn, g.ft, mu, threshold=threshold, on_violation="clip", boundary="allow")


def _part_fits(g: PressureGroup, claim: str) -> tuple:
    """The joint fitted to each snapshot of a group (``None`` where a fit fails); empty with
    one snapshot."""
    if g.n_snapshots < 2:
        return ()
    out = []
    for pn, pt in g.parts:
        try:
            out.append(_joint(PressureGroup(g.pressure, pn, pt, g.mu), claim))
        except (FitError, ClaimError):
            out.append(None)
    return tuple(out)


def correlation_vs_pressure(snapshots, *, mu=None, pressures=None, rtol: float = 0.05,
                            lc_test: int = 0, seed: int = 0) -> CorrelationTable:
    """``<xn xt>`` with its standard error, and ``lc`` from :func:`~maxforce.fit_joint`, per pressure.

    ``<xn xt> = <Fn Ft>/(<Fn><Ft>)`` (1 for uncorrelated forces) with a delta-method
    standard error; ``lc`` with the joint fit's observed-information standard error
    (Coulomb violations beyond rounding are clipped onto the edge, as the driver's capped
    contacts are). Intervals are ``estimate ± 1.96 s.e.``.

    Beside them: ``<xn xt> - <xn^2>``, the correlation beyond the wedge's own
    (:func:`maxforce.paper.criteria.wedge_excess`), with its pooled and snapshot-to-snapshot
    s.e.; ``lc`` fitted per snapshot (mean and s.e. over snapshots, two or more); and the
    likelihood-ratio test of ``lc = 0`` calibrated by ``lc_test`` parametric-bootstrap
    replicates (:func:`maxforce.paper.criteria.lc_lr_test`; ``0``, the default: not run;
    :func:`maxforce.paper.evaluate` runs 19), seeded by ``seed`` and the group's index.
    """
    rows, fits, parts = [], [], []
    for i, g in enumerate(group_by_pressure(snapshots, pressures=pressures, mu=mu, rtol=rtol)):
        r, se = _corr(g.fn, g.ft)
        ens = _ens_se([_corr(a, b)[0] for a, b in g.parts]) if g.n_snapshots >= 2 else math.nan
        f = _joint(g, "correlation_vs_pressure")
        fits.append(f)
        pf = _part_fits(g, "correlation_vs_pressure")
        parts.append(pf)
        lc, lcse = f.multipliers["lc"], float(f.stderr[4])
        m = f.stats.means
        lcp = float(coulomb_joint.paper_lc(m[1], m[3], m[4]))
        ex, ex_se = criteria.wedge_excess(g.fn, g.ft)
        ex_ens = (_ens_se([criteria.wedge_excess(a, b)[0] for a, b in g.parts if a.size >= 3])
                  if g.n_snapshots >= 2 else math.nan)
        lcs = [q.multipliers["lc"] for q in pf if q is not None]
        extra = dict(xnxt_wedge=float(np.mean(g.fn**2) / g.fn.mean() ** 2), excess=ex, excess_se=ex_se,
                     excess_ens_se=ex_ens, lc_ens_mean=float(np.mean(lcs)) if lcs else math.nan,
                     lc_ens_se=_ens_se(lcs), lc_legs=len(lcs))
        if lc_test:
            t = criteria.lc_lr_test(g.fn, g.ft, _need_mu(g, "correlation_vs_pressure"), replicates=lc_test,
                                    seed=(seed, i), fit=f)
            extra.update(lc_lr=t.statistic, lc_p=t.p, lc_p_wilks=t.p_wilks, lc_replicates=t.replicates,
                         lc_null_on_boundary=t.null_on_boundary)
        rows.append(CorrelationRow(g.pressure, int(g.fn.size), r, se, r - _Z95 * se, r + _Z95 * se, ens,
                                   lc, lcse, lc - _Z95 * lcse, lc + _Z95 * lcse, lcp, f.on_boundary,
                                   bool(abs(r - 1) > _Z95 * se),
                                   None if f.on_boundary else bool(abs(lc) > _Z95 * lcse), **extra))
    return CorrelationTable(tuple(rows), tuple(fits), tuple(parts))


# --------------------------------------------------------------------------- 3. P2(0,0;P)
def _log_p2_origin(fit) -> tuple[float, float]:
    """``log P2(0,0)`` in force units (``p2(0,0) / (<Fn><Ft>)``) and its delta-method s.e."""
    lam = np.array([fit.multipliers[k] for k in ("ln", "lnn", "lt", "ltt", "lc")])
    s = fit.slope
    lz = fit.dist.logZ
    val = -lz - math.log(fit.mean_fn) - math.log(fit.mean_ft)
    mom = fit.dist.moments()
    grad = np.zeros(8)
    grad[:5] = [mom["xn"], mom["xn2"], mom["xt"], mom["xt2"], mom["xnxt"]]  # -dlogZ/dlambda = <T>
    h = 1e-5 * s
    lzs = coulomb_joint.logZ(*lam, np.array([s - h, s + h]))
    grad[5] = -(lzs[1] - lzs[0]) / (2 * h)
    grad[6], grad[7] = -1.0 / fit.mean_fn, -1.0 / fit.mean_ft
    var = float(grad @ np.asarray(fit.cov) @ grad)
    return val, math.sqrt(max(var, 0.0))


@dataclass(frozen=True)
class OriginDensity(_Result):
    """``P2(0, 0; P)`` of the fitted joint (force units) and the power law ``c P^k`` fitted to it.

    Each point carries ``err``: the larger of its pooled delta-method s.e. and its
    snapshot-to-snapshot s.e. (``log_p2_ens_se``, from the joint fitted per snapshot), except
    that a pooled fit on the domain boundary (``on_boundary``) brings no pooled s.e. (it is the
    face's, not the data's): it carries the snapshot-to-snapshot one alone, or is left out.
    ``k_se`` is the weighted least-squares error, inflated by ``sqrt(chi2/dof)`` when that
    exceeds 1 (``chi2``, ``dof`` given); ``minus_two_inside``: ``-2`` lies in ``k ± 1.96 k_se``.
    ``normalized`` is ``p2(0, 0)`` of the mean-normalized joint (the part not fixed by
    the mean forces scaling with P). ``used`` marks the pressures in the line: a point
    without an error is left out; with fewer than 2 left ``k`` is NaN and
    ``minus_two_inside`` None (no statement). ``free_log_p2`` ± ``free_se``: the model-free
    estimate (:func:`maxforce.paper.criteria.origin_density_free`, corner ``h``) in force
    units, and ``k_free`` its exponent."""

    pressures: np.ndarray
    log_p2: np.ndarray
    log_p2_se: np.ndarray
    normalized: np.ndarray
    k: float
    k_se: float
    log_c: float
    chi2: float
    dof: int
    minus_two_inside: bool | None
    used: np.ndarray | None = None
    log_p2_ens_se: np.ndarray | None = None   # snapshot-to-snapshot s.e. of log P2(0,0) (per-snapshot fits)
    on_boundary: np.ndarray | None = None     # the pooled fit lies on the domain boundary
    err: np.ndarray | None = None             # the error each point carries in the line
    free_log_p2: np.ndarray | None = None     # model-free log P2(0,0) (criteria.origin_density_free)
    free_se: np.ndarray | None = None
    k_free: float = math.nan                  # the exponent of the model-free points
    k_free_se: float = math.nan
    h: float = math.nan                       # the corner triangle of the model-free estimate

    def __str__(self):
        out = ["P2(0,0;P) of the fitted joint (force units); the paper: ~ 1/P^2",
               f"{'P':>8} {'log P2(0,0)':>18} {'p2(0,0) normalized':>20}"]
        for p, v, e, q in zip(self.pressures, self.log_p2, self.log_p2_se, self.normalized):
            out.append(f"{p:8.4g} {_pm(v, e):>18} {q:20.4g}")
        left = "" if self.used is None or self.used.all() else \
            f"; left out (no s.e.): P = {', '.join(f'{p:.3g}' for p in self.pressures[~self.used])}"
        if self.free_log_p2 is not None:
            out.append(f"model-free (corner h = {self.h:g}): " + ", ".join(
                f"{p:.3g}: {_pm(v, e)}" for p, v, e in zip(self.pressures, self.free_log_p2, self.free_se))
                + f"; exponent {_pm(self.k_free, self.k_free_se)}")
        if self.minus_two_inside is None:
            out.append("exponent k: fewer than 2 pressures with a standard error" + left)
        else:
            out.append(f"exponent k = {self.k:.3f} ± {self.k_se:.2g} (chi2 = {self.chi2:.3g}, dof = {self.dof}); "
                       f"-2 {'inside' if self.minus_two_inside else 'outside'} the 95% interval" + left)
        return "\n".join(out)


def origin_density_exponent(snapshots, *, mu=None, pressures=None, rtol: float = 0.05,
                            fits=None, part_fits=None, h: float = 0.2) -> OriginDensity:
    """Fit ``log P2(0, 0; P) = log c + k log P`` over the pressures (weighted by the errors of
    :class:`OriginDensity`) and test the paper's ``k = -2``; a model-free estimate beside it.

    ``fits`` (a sequence of :class:`~maxforce.JointFit`, one per pressure group, e.g.
    ``CorrelationTable.joint_fits``) skips refitting, ``part_fits`` (per group, the fits
    per snapshot: ``CorrelationTable.part_fits``) likewise. ``h``: the corner of the
    model-free estimate (units of the mean forces).
    """
    groups = group_by_pressure(snapshots, pressures=pressures, mu=mu, rtol=rtol)
    if len(groups) < 2:
        raise ClaimError(f"origin_density_exponent needs at least 2 pressures; got {len(groups)}",
                         claim="origin_density_exponent", n_pressures=len(groups))
    if fits is None:
        fits = [_joint(g, "origin_density_exponent") for g in groups]
    if part_fits is None:
        part_fits = [_part_fits(g, "origin_density_exponent") for g in groups]
    P = np.array([g.pressure for g in groups])
    v, e = np.array([_log_p2_origin(f) for f in fits]).T
    q = np.array([math.exp(-f.dist.logZ) for f in fits])
    ens = np.array([_ens_se([_log_p2_origin(x)[0] for x in pf if x is not None]) for pf in part_fits])
    bnd = np.array([bool(f.on_boundary) for f in fits])
    pooled = np.where(bnd | ~np.isfinite(e) | ~(e > 0), np.nan, e)
    err = np.fmax(pooled, ens)           # NaN only where both are missing
    free = []
    for g in groups:
        d, de = criteria.origin_density_free(g.fn, g.ft, _need_mu(g, "origin_density_exponent"), h)
        lu = math.log(g.fn.mean()) + math.log(g.ft.mean())
        free.append((math.log(d) - lu, de / d) if d > 0 else (math.nan, math.nan))
    fv, fe = np.array(free).T
    tf = criteria.weighted_trend(np.log(P), fv, fe)
    more = dict(log_p2_ens_se=ens, on_boundary=bnd, err=err, free_log_p2=fv, free_se=fe,
                k_free=tf.slope, k_free_se=tf.se, h=float(h))
    # a point without an error (a boundary fit with one snapshot, an undefined covariance)
    # cannot be weighted: it is left out of the line (and listed in ``used``)
    used = np.isfinite(v) & np.isfinite(err) & (err > 0)
    if np.count_nonzero(used) < 2:
        return OriginDensity(P, v, e, q, math.nan, math.nan, math.nan, math.nan, 0, None, used, **more)
    t = criteria.weighted_trend(np.log(P)[used], v[used], err[used])
    k, kse = t.slope, t.se
    return OriginDensity(P, v, e, q, k, kse, t.intercept, t.chi2, t.dof, bool(abs(k + 2) <= _Z95 * kse),
                         used, **more)


# --------------------------------------------------------------------------- 4. coulomb gap
@dataclass(frozen=True)
class GapRow(_Result):
    """The coulomb gap ``y = (Ft - mu Fn)/<Ft>`` near 0 at one pressure.

    ``mass`` is the fraction of contacts with ``-band < y <= 0`` (binomial ``mass_se``, which
    treats contacts as independent; ``mass_ens_se``, the snapshot-to-snapshot s.e. with two or
    more snapshots, also carries the correlations within a packing),
    ``density0 = mass / band`` the measured density at ``0^-``; ``mass_pred``,
    ``density0_pred`` the fitted joint's (``coulomb_gap().cdf``, ``.pdf(0)``);
    ``at_limit`` the fraction within rounding of the Coulomb limit; ``edges``,
    ``hist``, ``pdf_pred``: the measured histogram density on ``[y_min, 0]`` and the
    prediction at the bin centres (Fig. probslip)."""

    pressure: float
    n: int
    band: float
    mass: float
    mass_se: float
    density0: float
    mass_pred: float
    density0_pred: float
    at_limit: float
    edges: np.ndarray
    hist: np.ndarray
    pdf_pred: np.ndarray
    mass_ens_se: float = math.nan


@dataclass(frozen=True)
class GapTable(_Result):
    """The pile-up at the Coulomb limit against pressure (Eq. Py, Fig. probslip)."""

    rows: tuple

    def __str__(self):
        b = self.rows[0].band if self.rows else math.nan
        out = [f"coulomb gap y = (Ft - mu Fn)/<Ft> near 0: mass in (-{b:g}, 0] measured (± binomial s.e. "
               "[snapshot s.e.]) vs fitted joint",
               f"{'P':>8} {'mass':>16} {'joint':>7} {'dens(0-)':>9} {'joint p(0)':>10} {'at limit':>8}"]
        for r in self.rows:
            ens = "" if math.isnan(r.mass_ens_se) else f"  [{r.mass_ens_se:.2g}]"
            out.append(f"{r.pressure:8.4g} {_pm(r.mass, r.mass_se, '{:.4f}'):>16} {r.mass_pred:7.4f} "
                       f"{r.density0:9.3f} {r.density0_pred:10.3f} {r.at_limit:8.4f}{ens}")
        return "\n".join(out)


def coulomb_gap_vs_pressure(snapshots, *, band: float = 0.05, bins: int = 40, y_min: float = -2.0,
                            mu=None, pressures=None, rtol: float = 0.05, fits=None,
                            limit_rtol: float = 1e-6) -> GapTable:
    """The density of ``y = (Ft - mu Fn)/<Ft>`` near ``0^-``, measured and from the fitted joint.

    Parameters
    ----------
    band : float
        Width (units of ``<Ft>``) of the band below 0 whose mass is the pile-up statistic.
    bins, y_min : int, float
        The histogram of ``y`` on ``[y_min, 0]`` returned for plotting.
    fits : sequence of JointFit, optional
        One per pressure group (skips refitting).
    limit_rtol : float
        Contacts with ``Ft >= mu Fn (1 - limit_rtol)`` count as at the limit.
    """
    if not band > 0:
        raise ClaimError(f"band must be > 0 (units of <Ft>); got {band!r}", claim="coulomb_gap_vs_pressure",
                         band=band)
    groups = group_by_pressure(snapshots, pressures=pressures, mu=mu, rtol=rtol)
    if fits is None:
        fits = [_joint(g, "coulomb_gap_vs_pressure") for g in groups]
    edges = np.linspace(y_min, 0.0, bins + 1)
    rows = []
    for g, f in zip(groups, fits):
        m = _need_mu(g, "coulomb_gap_vs_pressure")
        y = np.minimum((g.ft - m * g.fn) / g.ft.mean(), 0.0)
        n = y.size
        mass = float(np.count_nonzero(y > -band)) / n
        ft_mean = g.ft.mean()
        per = [float(np.mean((pt - m * pn) / ft_mean > -band)) for pn, pt in g.parts if pn.size]
        ens = _ens_se(per)
        gap = f.dist.coulomb_gap()
        # the joint's y is in units of its own <Ft>: same as the sample's without a threshold
        mp = float(gap.sf(-band))
        hist, _ = np.histogram(y, bins=edges)
        hist = hist / (n * np.diff(edges))
        centres = 0.5 * (edges[1:] + edges[:-1])
        rows.append(GapRow(g.pressure, n, band, mass, math.sqrt(mass * (1 - mass) / n), mass / band, mp,
                           float(gap.pdf(0.0)), float(np.mean(g.ft >= m * g.fn * (1 - limit_rtol))),
                           edges, hist, gap.pdf(centres), ens))
    return GapTable(tuple(rows))


# --------------------------------------------------------------------------- 5. N_s(P)
def slip_growth(P, pmax, b):
    """``g(P) = ((Pmax/P)^b - 1)/b``, and its ``b -> 0`` limit ``log(Pmax/P)``: the shape of
    ``N_s(P) = A g(P)`` in :func:`slip_count_divergence`."""
    L = np.log(pmax / np.asarray(P, float))
    if abs(b) < 1e-10:
        return L
    return np.expm1(b * L) / b


@dataclass(frozen=True)
class SlipLaw(_Result):
    """One model of ``N_s(P)`` fitted to the increments: ``A log(Pmax/P)`` (``b = 0``) or
    ``A ((Pmax/P)^b - 1)/b`` (a power law ``~ P^-b`` as P -> 0)."""

    name: str
    A: float
    A_se: float
    b: float
    b_se: float
    chi2: float
    dof: int
    aic: float


@dataclass(frozen=True)
class SlipDivergence(_Result):
    """``N_s(P)`` (Eq. defNs) averaged over legs, and the power law against the logarithm.

    ``se`` is the standard error of the mean over legs (the band), ``legs`` the count;
    ``preferred`` is the model with the lower AIC; ``p_log``: the likelihood-ratio p-value
    of the logarithm (``b = 0``) against the power law (one degree of freedom);
    ``grows``: the mean ``N_s`` increases at every step as P falls."""

    pressure: np.ndarray
    mean: np.ndarray
    se: np.ndarray
    legs: int
    power: SlipLaw
    log: SlipLaw
    preferred: str
    p_log: float
    grows: bool
    note: str = ""

    def curve(self, P, model: str = "power law") -> np.ndarray:
        """The fitted ``N_s`` of ``model`` ("power law" or "logarithm") at pressures ``P``."""
        m = {"power law": self.power, "logarithm": self.log}.get(model)
        if m is None:
            raise ClaimError(f"model must be 'power law' or 'logarithm'; got {model!r}", claim="curve",
                             model=model)
        return m.A * slip_growth(P, self.pressure[0], m.b)

    def __str__(self):
        out = [f"N_s(P) over {self.legs} decompression legs (Eq. defNs): mean ± s.e.",
               "  " + "  ".join(f"P={p:.3g}: {m:.4g}±{s:.2g}" for p, m, s in zip(self.pressure, self.mean, self.se))]
        for m in (self.power, self.log):
            out.append(f"  {m.name:9s}: A = {m.A:.4g} ± {m.A_se:.2g}, b = {m.b:.3f} ± {m.b_se:.2g}, "
                       f"chi2 = {m.chi2:.3g} (dof {m.dof}), AIC = {m.aic:.4g}")
        out.append(f"  preferred: {self.preferred}; p(logarithm vs power law) = {self.p_log:.3g}; "
                   f"grows as P falls: {self.grows}" + (f"\n  note: {self.note}" if self.note else ""))
        return "\n".join(out)


def _legs(legs):
    if hasattr(legs, "runs"):
        legs = legs.runs
    out = []
    for k, leg in enumerate(legs):
        got = leg.slip_curve() if hasattr(leg, "slip_curve") else leg
        if isinstance(got, (tuple, list)) and len(got) >= 2:
            p, ns = got[0], got[1]  # (P, N_s[, ...]): extra entries (errors, onsets) are ignored
        else:
            raise ClaimError(f"leg {k}: expected (P, N_s) or a Run; got {type(got).__name__}",
                             claim="slip_count_divergence", leg=k)
        p, ns = np.asarray(p, float), np.asarray(ns, float)
        if p.shape != ns.shape or p.ndim != 1 or p.size < 2:
            raise ClaimError(f"leg {k}: (P, N_s) must be two 1-d arrays of one length >= 2; got shapes "
                             f"{p.shape}, {ns.shape}", claim="slip_count_divergence", leg=k)
        out.append((p, ns))
    if not out:
        raise ClaimError("no decompression legs given", claim="slip_count_divergence", legs=0)
    n = {p.size for p, _ in out}
    if len(n) > 1:
        raise ClaimError(f"legs have different numbers of stages {sorted(n)}; they must follow one protocol",
                         claim="slip_count_divergence", stages=sorted(n))
    return out


def slip_count_divergence(legs, *, p_max: float | None = None) -> SlipDivergence:
    """Average ``N_s(P)`` over independent decompression legs and compare a power law with a logarithm.

    Parameters
    ----------
    legs : Ensemble, or sequence of Run or of ``(P, N_s)`` pairs
        Each leg from ``P_max`` down (``Run.slip_curve()``; ``N_s(P_max) = 0``), all
        through the same pressure steps.
    p_max : float, optional
        Count from this pressure instead of each leg's first (the stages above it, e.g.
        the paper's ``P = 83.5`` before its ``P_max = 35.4``, are dropped and ``N_s`` is
        re-zeroed there; stages within 5% of ``p_max`` are kept).

    Returns
    -------
    SlipDivergence

    Notes
    -----
    The models are fitted by weighted least squares to the *increments*
    ``Delta N_k = N_s(P_k) - N_s(P_{k-1})`` (independent from step to step, unlike the
    cumulative counts), weighted by their variance over legs (with one leg: the Poisson
    variance ``Delta N``, said in ``note``): ``A [g(P_k) - g(P_{k-1})]`` with
    ``g = ((Pmax/P)^b - 1)/b``, whose ``b -> 0`` limit is ``log(Pmax/P)``, so the
    logarithm is the power law's nested special case; ``b > 0`` is a power-law
    divergence ``~ P^-b``.
    """
    data = _legs(legs)
    if p_max is not None:
        k0 = int(np.argmax(data[0][0] <= p_max * 1.05))
        if not data[0][0][k0] <= p_max * 1.05 or data[0][0].size - k0 < 2:
            raise ClaimError(f"p_max = {p_max:g} leaves fewer than 2 stages of the legs (pressures "
                             f"{np.round(data[0][0], 4).tolist()})", claim="slip_count_divergence", p_max=p_max)
        data = [(p[k0:], ns[k0:] - ns[k0]) for p, ns in data]
    P = np.mean([p for p, _ in data], axis=0)
    N = np.array([ns for _, ns in data])
    mean = N.mean(axis=0)
    nl = len(data)
    dN = np.diff(N, axis=1)
    dmean = dN.mean(axis=0)
    note = ""
    if nl >= 2:
        se = N.std(axis=0, ddof=1) / math.sqrt(nl)
        var = dN.var(axis=0, ddof=1) / nl
    else:
        se = np.sqrt(mean)
        var = np.maximum(dmean, 1.0)
        note = "one leg: Poisson variances assumed (slips come in avalanches, so they understate the error)"
    var = np.maximum(var, 1e-12 * max(float(np.max(var)), 1.0))
    sig = np.sqrt(var)
    pmax = P[0]
    m = dmean.size

    def model(_, A, b):
        gv = slip_growth(P, pmax, b)
        return A * np.diff(gv)

    dof_p, dof_l = m - 2, m - 1
    A0 = float(np.sum(dmean) / max(slip_growth(P[-1:], pmax, 0.0)[0], 1e-300))
    lin = np.diff(slip_growth(P, pmax, 0.0))
    wl = 1.0 / var
    Al = float(np.sum(wl * lin * dmean) / np.sum(wl * lin * lin))
    Al_se = float(1.0 / math.sqrt(np.sum(wl * lin * lin)))
    chi_l = float(np.sum(wl * (dmean - Al * lin) ** 2))
    log = SlipLaw("logarithm", Al, Al_se, 0.0, 0.0, chi_l, dof_l, chi_l + 2.0)
    if m >= 3:
        try:
            (A, b), cov = optimize.curve_fit(model, None, dmean, p0=(A0, 0.1), sigma=sig,
                                             absolute_sigma=True, maxfev=20000)
            chi_p = float(np.sum(wl * (dmean - model(None, A, b)) ** 2))
            A_se, b_se = (float(x) for x in np.sqrt(np.diag(cov)))
        except (RuntimeError, ValueError) as e:
            raise ClaimError(f"the power-law fit to N_s(P) did not converge: {e}",
                             claim="slip_count_divergence", pressures=P.tolist()) from e
        power = SlipLaw("power law", float(A), A_se, float(b), b_se, chi_p, dof_p, chi_p + 4.0)
        p_log = float(stats.chi2.sf(max(chi_l - chi_p, 0.0), 1))
    else:
        power = SlipLaw("power law", math.nan, math.nan, math.nan, math.nan, math.nan, dof_p, math.nan)
        p_log = math.nan
        note = (note + "; " if note else "") + f"{m} increments: too few to fit the power law's exponent"
    preferred = "power law" if power.aic < log.aic else "logarithm"
    return SlipDivergence(P, mean, se, nl, power, log, preferred, p_log, bool(np.all(np.diff(mean) > 0)), note)


# --------------------------------------------------------------------------- the paper's table
def paper_comparison(tables) -> str:
    """The measured multipliers beside ``PAPER_TABLE`` at the paper's pressures.

    ``tables``: a :class:`MultiplierTable`, or a mapping of column names to tables (e.g.
    ``{"loading": ..., "unloading": ...}``). The nearest measured pressure within 5% is
    used; ``-`` where not measured, ``none: CV`` where no maxent marginal exists."""
    if isinstance(tables, MultiplierTable):
        tables = {"measured": tables}
    out = [f"{'P':>6} {'comp':>10} {'paper':>14} " + " ".join(f"{k + ' la':>16} {k + ' lb':>16}"
                                                               for k in tables)]
    for P, comps in PAPER_TABLE.items():
        for comp, (la, lb) in comps.items():
            cells = []
            for t in tables.values():
                r = t.at(P, comp)
                if r is None:
                    cells.append(f"{'-':>16} {'-':>16}")
                elif r.reason:
                    cells.append(f"{'none: CV':>16} {r.cv:16.2f}")
                else:
                    cells.append(f"{_pm(r.la, r.la_se):>16} {_pm(r.lb, r.lb_se):>16}")
            out.append(f"{P:6g} {comp:>10} {f'({la}, {lb})':>14} " + " ".join(cells))
    return "\n".join(out)
