r"""Fit reports: ``maxforce.report(results, path)`` writes what the library returned as a
directory a person can open and a script can read.

The page shows the fits of the maximum-entropy force distributions of V. S. Akella,
M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force Distributions in Frictional
Granular Media" (the source paper; its text gives no arXiv id): the marginal Eq. (21), the
Coulomb-masked joint Eq. (28), the coulomb gap Eq. (34) and the slip count ``N_s(P)``
Eq. (35).

Layout of the directory: ``index.html`` (no script, no network: figures beside it by
relative links), ``summary.md`` (the same text), each figure as ``.png`` and ``.svg``, and
``results.json`` whose ``numbers`` are every number the page shows at full precision and
``shown`` the text it shows them as.
"""
from __future__ import annotations

import datetime as _dt
import math
import platform
import warnings
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, MaxforceError
from ..grouping import POOL_RTOL
from . import _figures as figs
from ._comparison import comparison_section, is_table, model_names
from ._files import ReportDir, ReportError, prepare_dir
from ._page import Page, _label_pressure, short_paths
from ._paper import paper_section, reproduction_figure
from ._styles import StyleMap, using

__all__ = ["report", "ReportError", "prepare_dir", "reproduction_figure"]


# ------------------------------------------------------------------------------ sections
#: ``kind -> (render, matches, dispatch)``: one section per result type, registered by
#: :func:`section`, shown in registration order; an object is of the first kind (by
#: ``dispatch``) whose ``matches`` accepts it.
_SECTIONS: dict = {}


def section(kind, *, matches, dispatch):
    """Decorator: ``render(page, out, entries, ctx)`` shows the ``(label, object)`` entries of
    one result type ``kind`` (``ctx``: ``{"by": kind -> entries, "summ": data summaries}``);
    ``matches(obj)`` says whether an object is of that type, tried in ``dispatch`` order."""
    def deco(render):
        _SECTIONS[kind] = (render, matches, dispatch)
        return render
    return deco


def _never(obj):
    return False


# the Conclusions come first, before any figure: registered first, shown whatever the results
from ._conclusions import conclusions_section as _conclusions_section  # noqa: E402

section("conclusions", matches=_never, dispatch=-1)(_conclusions_section)
_conclusions_section.always = True


def _kind(obj):
    for kind, (_, matches, _) in sorted(_SECTIONS.items(), key=lambda kv: kv[1][2]):
        if matches(obj):
            return kind
    if isinstance(obj, dict) and "fit" in obj:
        # a failed fit ({"fit": FitError(...)}) is shown as a row saying why
        return "marginal" if isinstance(obj["fit"], Exception) else _kind(obj["fit"])
    return None


def _is(*where):
    """``matches`` for instances of the classes ``"module:Class"`` (imported when asked)."""
    def matches(obj):
        import importlib
        types = tuple(getattr(importlib.import_module(m, __package__), c)
                      for m, c in (w.split(":") for w in where))
        return isinstance(obj, types)
    return matches


def _flatten(results, label=None, out=None):
    """``(kind, label, item)`` for every object in ``results`` (an object, a list or tuple,
    or a mapping of labels to objects; ``{"fit": ..., ...}`` is one explicit entry)."""
    out = [] if out is None else out
    if isinstance(results, dict) and "fit" not in results:
        for k, v in results.items():
            _flatten(v, str(k) if label is None else f"{label} / {k}", out)
        return out
    if isinstance(results, (list, tuple)):
        for v in results:
            _flatten(v, label, out)
        return out
    kind = _kind(results)
    if kind is None:
        raise ReportError(f"report: cannot show a {type(results).__name__}; it takes "
                          "MarginalFit, JointFit, any other fit (a FitResult), Contacts, a "
                          "Run or Ensemble, an arviz InferenceData, a comparison table, a "
                          "paper Reproduction, or lists/mappings of those",
                          what=type(results).__name__)
    out.append((kind, label, results))
    return out


def _summaries(data):
    from ..contacts import Contacts
    from ..mapreduce import summarize

    return [(lab, summarize(c) if isinstance(c, Contacts) else c) for lab, c in data]


def _match(fit, candidates):
    """The candidate ``(name, MarginalSums)`` whose window statistics are the fit's."""
    st = fit.stats
    for name, s in candidates:
        if s.n == fit.n and s.threshold == st.threshold and s.upper == st.upper and \
                abs(s.mean - st.unit) <= 1e-9 * abs(st.unit):
            return name, s
    return None, None


def report(results, path, *, title=None, allow_symlink=False) -> Path:
    """Write a fit report of ``results`` into the directory ``path``.

    Parameters
    ----------
    results : object, list or mapping
        What the library returns: :class:`~maxforce.MarginalFit`, :class:`~maxforce.JointFit`,
        any other fit (a :class:`~maxforce.families.FitResult`: the forms', the edge mixture's),
        :class:`~maxforce.Contacts` (or :class:`~maxforce.mapreduce.SnapshotSummary`), a
        simulation :class:`~maxforce.ensemble.Run` or ``Ensemble``, an ``arviz.InferenceData``
        (from ``maxforce.bayes.sample``), a comparison table (an object with
        ``to_markdown()`` and ``rows`` or ``to_dict()``), a :class:`maxforce.paper.Reproduction`
        (every claim of the paper beside the measurement); or a list of them, or a mapping
        ``label -> object``. A marginal fit finds its data among the ``Contacts`` given
        (the snapshot, or all of them pooled, whose window statistics are the fit's); to
        pair explicitly pass ``{"fit": fit, "hist": ForceHistogram or "forces": array,
        "posterior": InferenceData, "component": "normal"}``, and for a joint
        ``{"fit": joint_fit, "fn": fn, "ft": ft}``.
    path : path
        The report directory: created; an earlier report there is overwritten, anything
        else is refused (:class:`ReportError`) before any work. Files are written only
        inside it and never through a symbolic link (each is written beside its name and
        renamed onto it: a link planted there is replaced, its target untouched); a path
        with a NUL byte or a name past 255 bytes is an
        :class:`~maxforce.errors.ArgumentError`; if the report fails, what it made is
        removed again (docs/reliability.md, "Where a report writes").
    title : str, optional
        The page title (escaped like every string).
    allow_symlink : bool, default False
        ``path`` may itself be a symbolic link to a directory elsewhere (refused otherwise):
        the report is then written into the link's target.

    Returns
    -------
    pathlib.Path
        ``path/index.html``.

    The figures are drawn in the report's own matplotlib style (``_figures.STYLE``) inside a
    ``rc_context``: the caller's ``matplotlib.rcParams`` are not changed.
    """
    from .._checks import check_bool
    if title is not None and not isinstance(title, str):
        raise ArgumentError("report", "title", title, "None or a string")
    check_bool(allow_symlink, "report", "allow_symlink")
    items = _flatten(results)            # what cannot be shown is refused before anything is made
    with figs.style(), ReportDir(path, allow_symlink=allow_symlink) as out:
        return _write(items, out, title)


def _write(items, out, title):
    from .. import __version__

    page = Page(str(title) if title is not None else "maxforce fit report")
    by = {k: [(lab, it) for kind, lab, it in items if kind == k] for k in _SECTIONS}
    # one colour and line style per model in every figure: the paper's form first, then the
    # compared models in the order they were requested
    styles = StyleMap(["maxent"] + [m for _, t in by.get("comparison", ()) for m in model_names(t)])
    ctx = {"by": by, "summ": _summaries(by["data"]), "styles": styles}
    _pools(page, items)
    with using(styles), figs.saving_in_parallel(out):
        for kind, (render, _, _) in _SECTIONS.items():
            if by[kind] or getattr(render, "always", False):
                render(page, out, by[kind], ctx)
    made = (f"maxforce {__version__}, written {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M UTC} "
            f"on {platform.node() or 'this machine'} ({platform.machine()}, Python "
            f"{platform.python_version()})")
    page.extra["styles"] = styles.to_dict()
    page.write(out, {"made": made, "maxforce_version": __version__,
                     "conclusions": list(getattr(page, "conclusions", []))})
    return out.path / "index.html"


# ------------------------------------------------------------------------------ sections
@section("data", matches=_is("..contacts:Contacts", "..mapreduce:SnapshotSummary"), dispatch=1)
def _data_render(page, out, entries, ctx):
    _data_section(page, out, ctx["summ"])


def _data_section(page, out, summ):
    page.section("data", "Data")
    rows, fig_rows = [], []
    pooled_rows = 0
    files = short_paths([s.provenance.get("file") or "(in memory)" for _, s in summ])
    for k, (lab, s) in enumerate(summ):
        prov = s.provenance
        key = f"data/{k}"
        dropped = ", ".join(f"{r}: {v}" for r, v in (prov.get("dropped") or {}).items()) or "none"
        used = s.normal.n + s.normal.n_excluded
        pooled_rows += s.rows
        rows.append([lab or f"snapshot {k + 1}", files[k],
                     prov.get("source", ""),
                     page.num(f"{key}/step", s.step) if s.step is not None else "n/a",
                     page.num(f"{key}/rows", s.rows), page.num(f"{key}/walls", s.walls),
                     page.num(f"{key}/negative", s.negative),
                     page.num(f"{key}/over_coulomb", s.over_coulomb),
                     page.num(f"{key}/used", used), _pressure_cell(page, key, s.pressure, lab),
                     dropped])
        fig_rows.append({"used": used, "pressure": s.pressure})
    page.para(f"{len(summ)} snapshot(s), {page.num('data/rows_total', pooled_rows)} contacts "
              "read. Particle-wall contacts and negative normal forces are left out of the "
              "fits (counted below); contacts over the Coulomb limit (ft > mu fn) are kept "
              "and counted.")
    page.table(["snapshot", "file", "source", "step", "rows read", "walls", "fn < 0", "ft > mu fn",
                "used", "pressure", "dropped by the source"], rows)
    notes = []
    for lab, s in summ:
        for n in s.provenance.get("notes") or ():
            if n not in notes:
                notes.append(n)
    for n in notes[:20]:
        page.para(f"note: {n}", "note")
    thr = {s.normal.threshold for _, s in summ}
    if thr != {0.0}:
        page.para("detection threshold on fn: " + ", ".join(
            page.num(f"data/threshold/{i}", t) for i, t in enumerate(sorted(thr))))
    if len(summ) > 1:
        figs.save(figs.data(fig_rows), out, "data")
        page.figure("data", "Contacts used and pressure per snapshot")


def _pressure_cell(page, key, value, label):
    """A pool's pressure as the report defines it once (:meth:`Page.pressure`), recorded
    under ``key/pressure`` too."""
    text = page.pressure(value, label)
    page.numbers[f"{key}/pressure"] = None if value is None else float(value)
    page.shown[f"{key}/pressure"] = text
    return text


def _pools(page, items):
    """Define each pool's pressure once, before any section shows one: from the labels of
    the entries that carry a pressure (a snapshot summary's, a fit's ``"pressure"``)."""
    for kind, lab, it in items:
        p = it.get("pressure") if isinstance(it, dict) else getattr(it, "pressure", None)
        if isinstance(p, (int, float, np.integer, np.floating)) and not isinstance(p, bool) \
                and math.isfinite(float(p)) and _label_pressure(lab, p) is not None:
            page.pressure(p, lab)


def _posterior_band(idata, fit, grid):
    """3%-97% quantiles of the pdf of ``x = F/fit.scale`` over (up to 200) posterior draws."""
    from ..marginal import maxent_marginal

    post = idata.posterior
    if "la" not in post or "lb" not in post:
        return None
    la = np.asarray(post["la"]).ravel()
    lb = np.asarray(post["lb"]).ravel()
    sc = np.asarray(post["scale"]).ravel() / fit.scale if "scale" in post else np.ones_like(la)
    take = np.linspace(0, la.size - 1, min(200, la.size)).astype(int)
    la, lb, sc = la[take, None], lb[take, None], sc[take, None]
    p = maxent_marginal(la, lb).pdf(grid[None, :] / sc) / sc
    return grid, np.quantile(p, 0.03, axis=0), np.quantile(p, 0.97, axis=0)


@section("marginal", matches=_is("..fitting:MarginalFit"), dispatch=2)
def _marginal_render(page, out, entries, ctx):
    _marginal_section(page, out, entries, ctx["summ"], ctx["by"]["data"])


def _marginal_section(page, out, entries, summ, data):
    from ..mapreduce import ForceHistogram, merge_all

    page.section("marginals", "Marginal fits")
    page.para("Maximum-likelihood fits of the maxent marginal p(x) = exp(-la x - lb x^2)/Z "
              "(Eq. (21)) to x = F/<F>, with standard errors from the observed information. "
              "Self-consistency: the multipliers recomputed from the fitted model's own mean "
              "and variance through the paper's root equation (Eqs. (24)-(25)).")
    cands = []
    for lab, s in summ:
        cands += [(f"{lab or s.file} normal", s.normal), (f"{lab or s.file} tangential", s.tangential)]
    if len(summ) > 1:
        try:
            pn, pt = merge_all([s for _, s in summ])
            cands += [("pooled normal", pn), ("pooled tangential", pt)]
        except MaxforceError:
            pass
    rows, shown_figs, trend, failed = [], [], {}, {}
    for k, (lab, e) in enumerate(entries):
        fit, extra = (e["fit"], e) if isinstance(e, dict) else (e, {})
        if isinstance(fit, Exception):
            page.numbers[f"marginal/{k}/label"] = lab
            reason = getattr(fit, "reason", type(fit).__name__)
            rows.append([lab or f"fit {k + 1}", "not fitted", f"({reason})", "", "", "", ""])
            failed.setdefault(reason, (lab, str(fit)))
            continue
        hist = extra.get("hist")
        if hist is None and extra.get("forces") is not None:
            hist = ForceHistogram.of(_window(np.asarray(extra["forces"], float), fit))
        name = extra.get("label") or lab
        if hist is None:
            mname, s = _match(fit, cands)
            if s is None and (fit.threshold or fit.upper is not None):
                mname, s = _match(fit, _windowed(data, fit))
            hist = None if s is None else s.hist
            name = name or mname
        name = name or f"fit {k + 1}"
        comp = extra.get("component") or ("tangential" if "tangential" in name else
                                            "normal" if "normal" in name else "")
        key = f"marginal/{k}"
        page.numbers[f"{key}/label"] = name
        sc = fit.self_consistency
        se = fit.stderr
        rows.append([name, page.num(f"{key}/n", fit.n),
                     page.num(f"{key}/la", fit.la, err=se[0]),
                     page.num(f"{key}/lb", fit.lb, err=se[1]),
                     page.num(f"{key}/scale", fit.scale, err=se[2]),
                     page.num(f"{key}/loglike", fit.loglike, 7),
                     page.num(f"{key}/self_consistency", sc["max_rel_diff"], 2)])
        if hist is not None and hist.n:
            sub = {"n": "\u2099", "t": "\u209c"}.get(comp[:1], "")
            xl = f"x{sub} = F{sub} / \u27e8F{sub}\u27e9 (dimensionless)"
            band = None
            if extra.get("posterior") is not None:
                xmax = float(hist.edges()[-1] / fit.scale)
                band = _posterior_band(extra["posterior"], fit, np.linspace(1e-4, xmax, 200))
            fig, dmax = figs.marginal(fit, hist, xl, band)   # in the report's styles
            figs.save(fig, out, f"marginal-{k}")
            shown_figs.append((f"marginal-{k}", f"{name}: histogram of F/<F> with the fitted "
                               "maxent pdf (linear and log axes) and the PP plot; largest "
                               "|ECDF - CDF| at the bin edges "
                               f"{page.num(f'{key}/pp_max', dmax, 2)}"))
        if extra.get("pressure") is not None:
            trend.setdefault(comp or "forces", []).append(
                (float(extra["pressure"]), fit.la, se[0], fit.lb, se[1]))
    page.table(["fit", "n", "la", "lb", "<F>", "loglike", "Eq. (24) check: max rel. diff"], rows)
    for reason, (lab, msg) in failed.items():
        page.para(f"({reason}), e.g. {lab}: {msg}", "note")
    series = {c: np.array(sorted(v)).T for c, v in trend.items() if len(v) > 1}
    if series:
        figs.save(figs.pressures(series), out, "multipliers-pressure")
        page.figure("multipliers-pressure", "The fitted multipliers against pressure (values "
                    "and errors as in the table)")
    for name, caption in shown_figs:
        page.figure(name, caption)




def _windowed(data, fit):
    """Candidates for a windowed fit: each Contacts' forces (walls and fn < 0 left out) in the
    fit's window."""
    from ..contacts import Contacts
    from ..mapreduce import MarginalSums

    out = []
    for lab, c in data:
        if not isinstance(c, Contacts):
            continue
        keep = (np.asarray(c.fn) >= 0) & (~c.wall if c.wall is not None else True)
        for comp, f in (("normal", c.fn), ("tangential", c.ft)):
            try:
                out.append((f"{lab or c.provenance.file} {comp}",
                            MarginalSums.of(np.asarray(f)[keep], threshold=fit.threshold,
                                            upper=fit.upper)))
            except MaxforceError:
                pass
    return out


def _window(x, fit):
    t = fit.threshold or 0.0
    u = math.inf if fit.upper is None else fit.upper
    return x[(x >= t) & (x < u)]


def _verdict(summary, attrs, nchain_indep):
    ess = float(summary["ess_bulk"].min()) if "ess_bulk" in summary else float("nan")
    from .._sampleattrs import SampleAttrs as K
    ntau = attrs.get(K.N_TAU, attrs.get("tau_multiple"))
    words = []
    ok = True
    if ntau is not None:
        ntau = float(np.min(ntau))
        if ntau >= 50:
            words.append(f"the chain is {ntau:.3g} autocorrelation times long (>= 50)")
        else:
            ok = False   # shown rounded down: 49.97 is not "50 (< 50)"
            words.append(f"the chain is only {math.floor(ntau * 10) / 10:g} autocorrelation "
                         "times long (< 50: run longer)")
    if math.isfinite(ess):
        if ess >= 400:
            words.append(f"the smallest bulk ESS is {ess:.0f} (>= 400)")
        else:
            ok = False
            words.append(f"the smallest bulk ESS is {ess:.0f} (< 400: too few effective draws)")
    if nchain_indep and "r_hat" in summary:
        rh = float(summary["r_hat"].max())
        words.append(f"r_hat of the independent ensembles is {rh:.3f}"
                     + (" (< 1.01)" if rh < 1.01 else " (>= 1.01: not converged)"))
        ok &= rh < 1.01
    return ("Converged: " if ok else "Not converged: ") + "; ".join(words) + "."


def _faces_text(page, key, attrs):
    """The face diagnostic of :func:`maxforce.bayes.sample` (joint families) as a sentence."""
    from .._sampleattrs import SampleAttrs as K
    from ..bayes import FACE_PILE
    tol = float(attrs.get(K.FACE_TOL, float("nan")))
    parts = [f"{f} {page.num(f'{key}/face/{f}', 100 * float(v), 3)} %"
             for f, v in zip(attrs[K.FACES], attrs[K.FACE_FRACTION])]
    piled = list(attrs.get(K.PILED_FACES, ()))
    head = (f"Piles against a face of the domain ({', '.join(piled)}): at least "
            f"{FACE_PILE:.0%} of the draws within {tol:g} of it, so the intervals describe the cut "
            "of the domain, not the data (sample() warned with what to do). "
            if piled else "Inside the domain (no face piled against). ")
    return head + f"Draws within {tol:g} of each face: " + ", ".join(parts) + "."


@section("bayes", matches=lambda o: hasattr(o, "posterior") and hasattr(o, "groups"),
         dispatch=5)
def _bayes_render(page, out, entries, ctx):
    _bayes_section(page, out, entries)


def _bayes_section(page, out, entries):
    import arviz as az
    from .._sampleattrs import SampleAttrs as K

    page.section("bayes", "Bayesian fits")
    for k, (lab, idata) in enumerate(entries):
        idata = idata["fit"] if isinstance(idata, dict) else idata
        name = lab or str(idata.attrs.get(K.FAMILY, f"posterior {k + 1}"))
        page.sub(name)
        key = f"bayes/{k}"
        # r_hat needs independent chains: one emcee ensemble gets the statistics and ESS only
        one = int(idata.posterior.sizes.get("chain", 1)) < 2
        summary = az.summary(idata, hdi_prob=0.94, kind="all" if not one else "stats")
        if one:
            ess = az.ess(idata, method="bulk")
            summary["ess_bulk"] = [float(ess[v].values) if ess[v].ndim == 0 else float("nan")
                                   for v in summary.index]
        tau = idata.attrs.get(K.TAU)
        if tau is not None:
            # per sampled parameter; maxforce.bayes stores one row per independent ensemble
            tau = np.asarray(tau, float)
            tau = tau.max(axis=0) if tau.ndim == 2 else np.atleast_1d(tau)
        sampled = list(idata.attrs.get(K.PARAMETERS, ()))
        rows = []
        for i, (pname, r) in enumerate(summary.iterrows()):
            if tau is None:
                t = None
            elif sampled:   # tau belongs to the sampled coordinates, not to derived ones
                t = tau[sampled.index(pname)] if pname in sampled and sampled.index(pname) < tau.size \
                    else None
            else:
                t = tau[i] if i < tau.size else None
            rows.append([pname, page.num(f"{key}/{pname}/mean", r["mean"]),
                         page.num(f"{key}/{pname}/sd", r["sd"], 3),
                         page.num(f"{key}/{pname}/hdi_3", r["hdi_3%"]),
                         page.num(f"{key}/{pname}/hdi_97", r["hdi_97%"]),
                         page.num(f"{key}/{pname}/ess_bulk", r["ess_bulk"], 4),
                         page.num(f"{key}/{pname}/tau", t, 3)])
        page.table(["parameter", "mean", "sd", "94% HDI low", "94% HDI high", "ESS (bulk)",
                    "tau (steps)"], rows)
        if tau is not None and sampled and not any(p in sampled for p in summary.index):
            # the sampler's coordinates are not the reported parameters (e.g. maxent's scaled
            # multipliers): tau is shown per sampled coordinate
            page.para("Integrated autocorrelation time (steps) of the sampled coordinates: "
                      + ", ".join(f"{p} {page.num(f'{key}/tau/{p}', t, 3)}"
                                  for p, t in zip(sampled, tau))
                      + ".", "tau")
        # independent ensembles only from sample()'s own count (walkers of one ensemble
        # are not independent chains, whatever the "chain" dimension of hand-made data)
        indep = int(idata.attrs.get(K.CHAINS, 1)) >= 2 and not one
        page.para(_verdict(summary, idata.attrs, indep), "verdict")
        if idata.attrs.get(K.FACES):
            page.para(_faces_text(page, key, idata.attrs), "faces")
        if not indep:
            page.para("The chains are the walkers of one emcee ensemble, which are not "
                      "independent: convergence is judged by the autocorrelation time, not "
                      "by r_hat.", "note")
        names = list(idata.posterior.data_vars)
        with warnings.catch_warnings():  # arviz 0.23's own deprecation noise from matplotlib
            warnings.simplefilter("ignore", DeprecationWarning)
            figs.save(figs.trace(idata, names), out, f"trace-{k}")
            page.figure(f"trace-{k}", f"{name}: posterior densities and traces (arviz)")
            if len(names) > 1:
                figs.save(figs.pair(idata, names), out, f"pair-{k}")
                page.figure(f"pair-{k}", f"{name}: pair plot of the posterior draws (binned)")


@section("comparison", matches=is_table, dispatch=6)
def _comparison_render(page, out, entries, ctx):
    comparison_section(page, out, entries, ctx["styles"])


@section("joint", matches=_is("..jointfit:JointFit"), dispatch=3)
def _joint_render(page, out, entries, ctx):
    _joint_section(page, out, entries, ctx["by"]["data"])


def _joint_section(page, out, entries, data):
    from ..contacts import Contacts, concatenate

    page.section("joint", "Joint")
    page.para("Maximum-likelihood fit of the Coulomb-masked joint p2(xn, xt) (Eq. (28)) on the "
              "wedge 0 <= xt <= s xn, s = mu <Fn>/<Ft>, and the distribution of the coulomb gap "
              "y = xt - s xn (Eq. (34)) it predicts.")
    pools = [c for _, c in data if isinstance(c, Contacts)]
    for k, (lab, e) in enumerate(entries):
        fit, extra = (e["fit"], e) if isinstance(e, dict) else (e, {})
        name = extra.get("label") or lab or f"joint fit {k + 1}"
        page.sub(name)
        key = f"joint/{k}"
        page.numbers[f"{key}/label"] = name
        vals = [*fit.multipliers.values(), fit.slope, fit.mean_fn, fit.mean_ft]
        page.table(["parameter", "value"],
                   [[nm, page.num(f"{key}/{nm}", v, err=se)]
                    for nm, v, se in zip(fit.names, vals, fit.stderr)])
        rep = ", ".join(f"{r} {v}" for r, v in fit.repairs.items() if v) or "none"
        page.para(f"n = {page.num(f'{key}/n', fit.n)} contacts, loglike "
                  f"{page.num(f'{key}/loglike', fit.loglike, 7)}; Coulomb repairs: {rep}.")
        if fit.on_boundary:
            page.para("Boundary fit: the likelihood maximum lies on the boundary of the "
                      "family's domain (the quadratic form vanishes along the direction xt/xn "
                      f"= {page.num(f'{key}/direction', fit.direction)}): the data are broader "
                      "than every member with their moments, which are not matched; errors are "
                      "conditional on that face (docs/joint.md).", "verdict")
        else:
            page.para("Interior fit: the model matches the data's five moments.", "verdict")
        fn, ft = extra.get("fn"), extra.get("ft")
        if fn is None:
            for c in pools + ([concatenate(pools)] if len(pools) > 1 else []):
                c = c.drop_walls()
                pos = np.asarray(c.fn) > 0
                if int(pos.sum()) == fit.n and math.isclose(float(np.mean(c.fn[pos])),
                                                            fit.stats.unit_n, rel_tol=1e-9):
                    fn, ft = c.fn[pos], c.ft[pos]
                    break
        if fn is None:
            continue
        fn, ft = np.asarray(fn, float), np.asarray(ft, float)
        xn, xt = fn / fit.mean_fn, ft / fit.mean_ft
        fig = figs.joint(fit, xn, xt, f"slope s = {fit.slope:.3g}")   # the report's styles
        figs.save(fig, out, f"joint-{k}")
        page.figure(f"joint-{k}", f"{name}: data over the fitted joint, its marginals and the "
                    "coulomb gap")


def _pool_of(page, target):
    """The text of the pool whose pressure lies within :data:`POOL_RTOL` of a stage's
    ``target`` (the nearest; :meth:`Page.pressure`'s text), or ``"not pooled"``."""
    near = [p for p in page.pressures if abs(p["value"] / target - 1.0) <= POOL_RTOL] \
        if target > 0 else []
    if not near:
        return "not pooled"
    return min(near, key=lambda p: abs(p["value"] / target - 1.0))["shown"]


@section("simulation", matches=_is("..ensemble:Run", "..ensemble:Ensemble"), dispatch=4)
def _simulation_render(page, out, entries, ctx):
    _simulation_section(page, out, entries)


def _simulation_section(page, out, entries):
    from ..ensemble import Ensemble

    page.section("simulation", "Simulation")
    for k, (lab, sim) in enumerate(entries):
        runs = list(sim.runs) if isinstance(sim, Ensemble) else [sim]
        first = runs[0]
        scene = first.scene
        name = lab or f"{len(runs)} run(s) of the scene"
        page.sub(name)
        key = f"simulation/{k}"
        page.para(f"{page.num(f'{key}/runs', len(runs))} packing(s) of "
                  f"{page.num(f'{key}/disks', scene.packing.n)} disks, mu = "
                  f"{page.num(f'{key}/mu', scene.physics.mu)}, {scene.physics.contact} contacts.")
        st = first.stages
        cols = {c: np.mean([np.asarray(r.stages[c], float) for r in runs], axis=0)
                for c in ("target", "pressure_walls", "phi", "residual")}
        rows = []
        pooled = bool(page.pressures)
        for i in range(len(st["target"])):
            rows.append([str(st["phase"][i]),
                         page.num(f"{key}/stage/{i}/target", float(cols["target"][i])),
                         page.num(f"{key}/stage/{i}/pressure", float(cols["pressure_walls"][i])),
                         page.num(f"{key}/stage/{i}/phi", float(cols["phi"][i])),
                         page.num(f"{key}/stage/{i}/residual", float(cols["residual"][i]), 2)]
                        + ([_pool_of(page, float(cols["target"][i]))] if pooled else []))
        page.table(["phase", "target P", "measured P at the walls (mean over packings)",
                    "phi (mean)", "residual (mean)"]
                   + (["its pool's P (the other sections)"] if pooled else []), rows)
        if pooled:
            page.para("The stage pressures here are the walls' at the end of each stage, "
                      "averaged over every packing; a pool's pressure (the last column, its "
                      "label, the Data table) is the mean measured pressure of the snapshots "
                      "pooled in it, without those left out for ending more than "
                      f"{POOL_RTOL:.0%} from the target, and is written the same everywhere.",
                      "note")
        slips = None
        if "slips" in scene.measure:
            try:
                curve = (sim if isinstance(sim, Ensemble) and len(runs) > 1 else first).slip_curve()
                slips = (curve.pressure, curve.n_s, curve.stderr if curve.runs > 1 else None)
            except MaxforceError:
                slips = None
        if slips is not None:
            page.table(["P", "N_s(P)"] + (["s.e."] if slips[2] is not None else []),
                       [[page.num(f"{key}/slips/{i}/P", float(p)),
                         page.num(f"{key}/slips/{i}/Ns", float(n))]
                        + ([page.num(f"{key}/slips/{i}/se", float(slips[2][i]), 2)]
                           if slips[2] is not None else [])
                        for i, (p, n) in enumerate(zip(slips[0], slips[1]))])
        figs.save(figs.simulation(cols, slips), out, f"simulation-{k}")
        page.figure(f"simulation-{k}", f"{name}: pressure, residual and packing fraction per "
                    "stage, and the slips N_s(P) on decompression")


@section("fit", matches=_is("..families.base:FitResult"), dispatch=7)
def _fit_section(page, out, entries, ctx):
    """Any other fit (:class:`~maxforce.families.FitResult`: the forms', the edge
    mixture's, a fit on a face): its parameters with their errors and the criteria."""
    page.section("fits", "Other fits")
    for k, (lab, fit) in enumerate(entries):
        fit = fit["fit"] if isinstance(fit, dict) else fit
        name = getattr(fit, "family", "") or type(fit).__name__
        page.sub(lab or name)
        key = f"fit/{k}"
        rows = [[n, page.num(f"{key}/{n}", v), page.num(f"{key}/{n}/stderr", e, 3)]
                for n, v, e in zip(fit.names, fit.values, fit.stderr)]
        page.table(["parameter", "value", "std. error"], rows)
        page.para(f"n = {fit.n}, log-likelihood {page.num(f'{key}/loglike', fit.loglike, 8)}, "
                  f"AIC {page.num(f'{key}/aic', fit.aic, 8)}, BIC "
                  f"{page.num(f'{key}/bic', fit.bic, 8)}; "
                  + _certification(fit)
                  + (f"; {fit.message}" if fit.message else ""), "verdict")


def _certification(fit) -> str:
    """The fit's verdict in the one rule of ``FitResult`` (docs/compare.md, "What converged
    means"): the optimum certified or not, and what its errors are."""
    ok = getattr(fit, "optimum_ok", None)
    ok = bool(fit.converged) if ok is None else bool(ok)
    if not ok:
        note = getattr(fit, "optimum_note", "")
        return "optimum NOT certified: not a result" + (f" ({note})" if note else "")
    unc = getattr(fit, "uncertainty", None) or ("hessian" if fit.converged else "none")
    return {"hessian": "optimum certified; errors from the observed information (Hessian)",
            "profile": "optimum certified; errors from profile-likelihood intervals (no Hessian "
                       "at a kinked or bounded optimum)",
            }.get(unc, "optimum certified; NO uncertainty (no Hessian, no profile): the values "
                       "carry no errors")


@section("paper", matches=_is("..paper:Reproduction"), dispatch=0)
def _paper_render(page, out, entries, ctx):
    paper_section(page, out, entries)
