"""Probe of the inference layer's input gate (issue 22, parts 1, 2 and 7).

Runs a few hundred generated bad and edge inputs over ``bayes.sample``, the families'
``fit``, ``compare`` and ``report``; checks each returned number against an independent
calculation (closed-form MLEs, ``scipy.stats`` fits, the unscaled run for scaled forces, the
unmasked data for masked arrays) or expects a clear maxforce error, and prints the count per
class:

* ``right``: the result matches its reference;
* ``clear``: a ``maxforce.MaxforceError`` (its message names the argument or the data);
* ``wrong``: a result that does not match its reference (silently wrong);
* ``raw``: any other exception (numpy's, emcee's, Python's);
* ``slow``: a call past ``--slow`` seconds (default 30);
* ``memory``: a ``MemoryError``.

Usage: ``python benchmarks/probe_inference.py [--seed 0] [--slow 30] [--quick]``
(``--quick``: a quarter of the cases). Prints one line per case that is not right or clear,
then the counts (the table in docs/reliability.md, "The inference layer").
"""
from __future__ import annotations

import argparse
import math
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import stats

import maxforce
from maxforce import bayes, families
from maxforce.errors import MaxforceError

CLASSES = ("right", "clear", "wrong", "raw", "slow", "memory")


def _x(n=200, seed=5):
    return maxforce.maxent_marginal(-0.65, 0.58).rvs(n, random_state=np.random.default_rng(seed))


def _rows(n=300, seed=1):
    rng = np.random.default_rng(seed)
    fn = rng.exponential(1.0, n) + 0.05
    ft = 0.3 * fn * rng.uniform(size=n)
    ft[: n // 8] = 0.3 * fn[: n // 8]
    return np.column_stack([fn, ft])


def _quiet(f):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return f()


# --------------------------------------------------------------------------- cases
def bad_argument_cases():
    """(label, call): arguments each entry point must refuse with a clear error."""
    X = _x()
    S = dict(steps=40, progress=False, predictive=False, log_likelihood=False)
    bad_sample = [("steps", v) for v in (float("nan"), "foo", 10**12, 5, True, 1.5, None)]
    bad_sample += [("chains", v) for v in (0, -1, 2**40, 1.5, "2")]
    bad_sample += [("walkers", v) for v in (2**31, 1, 0, -4, 3.5)]
    bad_sample += [("draws", v) for v in (0, 1, -3, 2.5)]
    bad_sample += [("seed", v) for v in (-1, 1.5, "x", [1.5])]
    bad_sample += [("unit", v) for v in (1e-300, 0.0, float("nan"), -1.0, float("inf"), "x", 1e300)]
    bad_sample += [("n_tau", v) for v in (float("nan"), -1, 0, "x", 1e9)]
    bad_sample += [("max_steps", v) for v in (0, 5, 10**13, float("nan"))]
    bad_sample += [("threshold", v) for v in (float("nan"), -1, "x", [1, 2], 1e9)]
    bad_sample += [("upper", v) for v in (float("nan"), -1, "x", 0.0)]
    bad_sample += [("progress", "x"), ("predictive", "yes"), ("log_likelihood", "foo"),
                   ("mle", [1.0]), ("mle", [float("nan"), 1.0]),
                   ("prior", {"la_s": stats.norm([0, 1], 1)}), ("prior", {"la_s": 3}),
                   ("prior", {"nope": stats.norm()}), ("prior", [1]),
                   ("prior", {"la_s": lambda v: 0.0}),
                   ("prior", {"lb_s": stats.norm(0, 1)})]
    for model in ("maxent", "q-model"):
        for k, v in bad_sample:
            kw = {**S, k: v}
            if k == "max_steps":
                kw["steps"] = "auto"             # (the cap bounds only steps="auto")
            yield f"sample({model}, {k}={v!r:.40})", (lambda m=model, kw=kw: bayes.sample(m, X, **kw))
    yield "sample(model=3)", lambda: bayes.sample(3, X, **S)
    yield "sample(model='nope')", lambda: bayes.sample("nope", X, **S)
    C = dict(loo=False, bootstrap=0)
    bad_compare = [("alpha", v) for v in (float("nan"), 0, 1, "x", 1.5)]
    bad_compare += [("bootstrap", v) for v in (-1, 5, "x", 2.5, True, 10**9)]
    bad_compare += [("seed", v) for v in (-1, 1.5, "x")]
    bad_compare += [("loo", v) for v in ("x", 2)]
    bad_compare += [("loo_observations", v) for v in (-5, 0, 2.5, "x")]
    bad_compare += [("sample_kwargs", v) for v in (3, {"nope": 1}, {"steps": float("nan")},
                                                   {"chains": 0})]
    bad_compare += [("models", v) for v in ("maxent", ["maxent"], ["maxent", "nope"], 3,
                                            ["maxent", "maxent"])]
    bad_compare += [("threshold", v) for v in (float("nan"), -1, "x")]
    bad_compare += [("upper", v) for v in (-1, float("nan"))]
    for k, v in bad_compare:
        kw = {**C, k: v}
        if k == "sample_kwargs":
            kw["loo"] = True
        yield f"compare({k}={v!r:.40})", (lambda kw=kw: maxforce.compare(X, **kw))
    for name in families.available():
        fam = families.get(name)
        data = X if fam.base_measure == "force" else _rows()
        if fam.base_measure != "force":
            fam = type(fam)(mu=0.3) if name != "joint-log-edge" else type(fam)(mu=0.3, interior="joint-log")
        if name in ("joint-log", "joint-log-edge"):     # seconds per fit: the errors only
            bad = [("unit", 0.0), ("threshold", float("nan"))]
        else:
            bad = [("unit", v) for v in (1e-300, 0.0, float("nan"), "x", -2.0)]
            bad += [("threshold", v) for v in (float("nan"), -1.0, "x", 1e9)]
            bad += [("upper", v) for v in (float("nan"), -1.0, "x")]
        for k, v in bad:
            yield f"{name}.fit({k}={v!r:.30})", (lambda f=fam, d=data, k=k, v=v: f.fit(d, **{k: v}))
    fit = maxforce.fit_marginal(X)
    for k, v in (("title", 3), ("title", b"x"), ("allow_symlink", "yes")):
        yield f"report({k}={v!r})", (lambda k=k, v=v: maxforce.report(fit, Path(tempfile.mkdtemp()) / "r",
                                                                       **{k: v}))
    yield "report(path with NUL)", lambda: maxforce.report(fit, "bad\x00name")
    yield "report(name of 300 characters)", lambda: maxforce.report(fit, "x" * 300)


def bad_data_cases():
    """(label, call): data each entry point must refuse (complex, text, rows for a marginal,
    NaN, negative, all masked, too few, inf ft, violations under 'raise')."""
    X = _x()
    R = _rows()
    data = {"complex": X.astype(complex), "text": np.array(["1", "2", "3"] * 10),
            "object": np.array([1.0, None, 2.0] * 10, dtype=object),
            "rows": np.column_stack([X, 0.2 * X]), "nan": np.r_[X, np.nan],
            "inf": np.r_[X, np.inf], "negative": np.r_[X, -1.0],
            "all masked": np.ma.array(X, mask=np.ones(X.size, bool)), "two": X[:2],
            "empty": np.empty(0), "constant zero": np.zeros(50)}
    for lab, d in data.items():
        for model in ("maxent", "exponential", "q-model", "weibull"):
            yield f"{model}.fit({lab})", (lambda m=model, d=d: families.get(m).fit(d))
        yield f"sample(maxent, {lab})", (lambda d=d: bayes.sample("maxent", d, steps=40, progress=False,
                                                                  predictive=False))
        yield f"compare({lab})", (lambda d=d: maxforce.compare(d, ["exponential", "maxent"], loo=False,
                                                             bootstrap=0))
    r_inf = R.copy()
    r_inf[3, 1] = np.inf
    r_neg = R.copy()
    r_neg[3, 1] = -0.1
    r_over = R.copy()
    r_over[:5, 1] = 2.5 * 0.3 * r_over[:5, 0]
    jdata = {"ft inf": r_inf, "ft negative": r_neg, "1-D": R[:, 0], "3 columns": np.c_[R, R[:, 0]],
             "complex": R.astype(complex), "nan fn": np.r_[R, [[np.nan, 0.1]]]}
    for lab, d in jdata.items():
        for name in ("joint", "joint-edge", "joint-banded"):
            yield f"{name}.fit({lab})", (lambda n=name, d=d: type(families.get(n))(mu=0.3).fit(d))
    yield "joint.fit(2.5x over the limit, on_violation='raise')", \
        lambda: families.JointFamily(mu=0.3).fit(r_over)


def reference_cases():
    """(label, call, check): results whose numbers are checked against an independent
    calculation; ``check(result)`` returns True when right."""
    X = _x()
    rng = np.random.default_rng(7)
    E = rng.exponential(2.0, 300)
    # masks honoured: the masked fit equals the fit of the unmasked entries
    for name in ("maxent", "exponential", "q-model", "weibull", "radjai-roux"):
        m = np.zeros(X.size, bool)
        m[::5] = True
        xm = np.ma.array(np.where(m, 1e6, X), mask=m)
        ref = _quiet(lambda n=name: families.get(n).fit(X[~m]))
        yield (f"{name}.fit(masked)", lambda n=name, xm=xm: families.get(n).fit(xm),
               lambda f, ref=ref, k=int(m.sum()): (abs(f.loglike - ref.loglike) < 1e-8 * abs(ref.loglike)
                                                   and f.n_excluded == ref.n_excluded + k))
    # the exponential's MLE is the mean (closed form); scaled by 10^k
    for k in (-300, -200, -100, -17, 0, 33, 150, 250, 300):
        yield (f"exponential.fit(E * 1e{k})", lambda k=k: families.get("exponential").fit(E * 10.0**k),
               lambda f, k=k: abs(f.theta[0] / 10.0**k / E.mean() - 1) < 1e-7)
    # Weibull against scipy's own fit (floc=0)
    c, _, sc = stats.weibull_min.fit(X, floc=0)
    for k in (-250, 0, 250):
        yield (f"weibull.fit(X * 1e{k}) vs scipy", lambda k=k: families.get("weibull").fit(X * 10.0**k),
               lambda f, k=k: (abs(f.theta[0] / c - 1) < 1e-4 and abs(f.theta[1] / 10.0**k / sc - 1) < 1e-4))
    # every family's fit at 10^k against its unscaled fit
    base = {n: _quiet(lambda n=n: families.get(n).fit(X)) for n in ("maxent", "q-model", "exponential")}
    for n, f0 in base.items():
        for k in (-300, -250, -120, -45, 45, 120, 250, 300):
            yield (f"{n}.fit(X * 1e{k}) vs unscaled", lambda n=n, k=k: families.get(n).fit(X * 10.0**k),
                   lambda f, f0=f0, k=k: (abs(f.loglike + X.size * k * math.log(10) - f0.loglike) < 1e-7
                                          * abs(f0.loglike) and f.converged == f0.converged))
    R = _rows()
    J = families.JointFamily(mu=0.3, on_violation="clip")
    f0 = J.fit(R)
    for k in (-300, -150, 150, 300):
        yield (f"joint.fit(R * 1e{k}) vs unscaled", lambda k=k: J.fit(R * 10.0**k),
               lambda f, k=k: all(abs(a - b) < 1e-8 * max(1, abs(b)) for a, b in
                                  zip(f.values[:6], f0.values[:6])))
    # Coulomb violations counted the same by every joint family
    r_over = R.copy()
    r_over[:5, 1] = 2.5 * 0.3 * r_over[:5, 0]
    for name in ("joint-edge", "joint-banded"):
        yield (f"{name}.fit(5 contacts at 2.5x the limit) counts them",
               lambda n=name: type(families.get(n))(mu=0.3).fit(r_over),
               lambda f: f.repairs["clipped"] == 5)
    yield ("JointFamily(clip).fit(5 at 2.5x) counts them",
           lambda: families.JointFamily(mu=0.3, on_violation="clip").fit(r_over),
           lambda f: f.repairs["clipped"] == 5)
    # the sampler: exponential scale, conjugate check (Jeffreys-like log-normal prior is the
    # default; with n = 300 the posterior mean is within 3 sd of the MLE) and scaled forces
    for k in (-300, -200, 0, 200, 300):
        yield (f"sample(exponential, E * 1e{k})",
               lambda k=k: _quiet(lambda: bayes.sample("exponential", E * 10.0**k, steps=200, seed=1,
                                                       progress=False, predictive=False)),
               lambda d, k=k: (abs(float(d.posterior["scale"].mean()) / 10.0**k - E.mean())
                               < 3 * E.mean() / math.sqrt(E.size) and np.all(np.isfinite(d.attrs["tau"]))))
    for k in (-300, 250):
        yield (f"sample(maxent, X * 1e{k}) vs unscaled mle",
               lambda k=k: _quiet(lambda: bayes.sample("maxent", X * 10.0**k, steps=100, seed=1,
                                                       progress=False, predictive=False)),
               lambda d: np.allclose(d.attrs["mle"], _MAXENT_MLE(), rtol=1e-4))
    for k in (-300, -100, 100, 300):
        yield (f"compare(X * 1e{k}) vs unscaled",
               lambda k=k: _quiet(lambda: maxforce.compare(X * 10.0**k, ["exponential", "maxent", "q-model"],
                                                           loo=False, bootstrap=0)),
               lambda c: [r["model"] for r in c.rows] == _CMP_ORDER())
    fit = maxforce.fit_marginal(X)
    for k in (-300, 300):
        yield (f"report(fit of X * 1e{k})",
               lambda k=k: _quiet(lambda: maxforce.report({"fit": maxforce.fit_marginal(X * 10.0**k),
                                                           "forces": X * 10.0**k},
                                                          Path(tempfile.mkdtemp()) / "r")),
               lambda p: Path(p).is_file())
    yield ("report(fit)", lambda: maxforce.report(fit, Path(tempfile.mkdtemp()) / "r"),
           lambda p: Path(p).is_file())


_cache = {}


def _MAXENT_MLE():
    if "mle" not in _cache:
        d = _quiet(lambda: bayes.sample("maxent", _x(), steps=100, seed=1, progress=False, predictive=False))
        _cache["mle"] = d.attrs["mle"]
    return _cache["mle"]


def _CMP_ORDER():
    if "cmp" not in _cache:
        c = _quiet(lambda: maxforce.compare(_x(), ["exponential", "maxent", "q-model"], loo=False,
                                            bootstrap=0))
        _cache["cmp"] = [r["model"] for r in c.rows]
    return _cache["cmp"]


# --------------------------------------------------------------------------- running
def run_one(call, check, slow):
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call()
    except MemoryError:
        return "memory", "MemoryError"
    except MaxforceError as e:
        cls = "clear" if check is None else "wrong"
        return ("slow" if time.perf_counter() - t0 > slow else cls), f"{type(e).__name__}: {str(e)[:100]}"
    except Exception as e:   # noqa: BLE001 - that is what the probe counts
        return "raw", f"{type(e).__name__}: {str(e)[:100]}"
    if time.perf_counter() - t0 > slow:
        return "slow", f"{time.perf_counter() - t0:.1f} s"
    if check is None:
        return "wrong", f"accepted, returned {type(out).__name__}"
    try:
        ok = bool(check(out))
    except Exception as e:   # noqa: BLE001
        return "wrong", f"check failed: {type(e).__name__}: {e}"
    return ("right" if ok else "wrong"), ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slow", type=float, default=30.0)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    cases = [(lab, call, None) for lab, call in bad_argument_cases()]
    cases += [(lab, call, None) for lab, call in bad_data_cases()]
    cases += list(reference_cases())
    if args.quick:
        cases = cases[::4]
    counts = dict.fromkeys(CLASSES, 0)
    t0 = time.perf_counter()
    for lab, call, check in cases:
        cls, note = run_one(call, check, args.slow)
        counts[cls] += 1
        if cls not in ("right", "clear"):
            print(f"{cls:7s} {lab}: {note}", flush=True)
    print(f"\n{len(cases)} inputs in {time.perf_counter() - t0:.0f} s: "
          + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return counts


if __name__ == "__main__":
    main()
