"""Speed and accuracy-cost benchmarks of the Coulomb-masked joint (issue 3, part 4), and
the figures of docs/joint.md.

    python benchmarks/bench_joint.py              # Markdown tables
    python benchmarks/bench_joint.py --check      # exit 1 if a speed target is missed
    python benchmarks/bench_joint.py --figures    # also write docs/figures/joint_*.png

Speed is reported as ratios against a baseline timed in the same process (best of
several repeats). Accuracy is measured against the mpmath references in
tests/reference/joint_reference.json (Cartesian iterated quadrature at 40 digits).
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np

from scipy import integrate

from _timing import best  # noqa: E402  (benchmarks/ is on sys.path when run as a script)
import maxforce as mf
from maxforce import coulomb_joint
from maxforce._angular import log_moments

ROOT = Path(__file__).resolve().parents[1]
REF = json.loads((ROOT / "tests" / "reference" / "joint_reference.json").read_text())
ACC_CASES = ["basic", "indefinite", "negative_ltt", "full_quadrant", "apex", "near_exponential",
             "gauss_inside"]


def dblquad_logz(p, eps):
    # Python floats: with numpy scalars in the integrand dblquad runs ~2.3x slower
    ln, lnn, lt, ltt, lc, s = (float(v) for v in p)
    f = lambda y, x: math.exp(-(ln * x + lnn * x * x + lt * y + ltt * y * y + lc * x * y))
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                z = integrate.dblquad(f, 0, np.inf, 0, lambda x: s * x, epsabs=0, epsrel=eps)[0]
            except OverflowError:
                return math.inf
    return math.log(z) if z > 0 and math.isfinite(z) else math.nan


def mc_logz(p, n, seed=0):
    """Importance sampling from independent exponentials with the reference's means."""
    ln, lnn, lt, ltt, lc, s = p
    m = REF_BY_PARAMS[tuple(p)]["moments"]
    rng = np.random.default_rng(seed)
    mn, mt = m["xn"], m["xt"]
    x = rng.exponential(mn, n)
    y = rng.exponential(mt, n)
    logq = -x / mn - y / mt - math.log(mn * mt)
    logf = -(ln * x + lnn * x * x + lt * y + ltt * y * y + lc * x * y)
    w = np.where(y <= s * x, logf - logq, -np.inf)
    mx = np.max(w)
    return mx + math.log(np.mean(np.exp(w - mx))) if np.isfinite(mx) else -math.inf


REF_BY_PARAMS = {tuple(r["params"]): r for r in REF.values()}
ROUNDS = 7
SPEED_CASES = ["basic", "apex", "indefinite", "negative_ltt", "near_exponential", "closed_wedge",
               "full_quadrant", "paper_low_pressure", "gauss_inside", "gauss_outside"]


# --------------------------------------------------------------------------------------
def speed():
    rows = []
    p0 = np.array(REF["basic"]["params"])
    counter = itertools.count()
    for name in SPEED_CASES:
        ph = np.array(REF[name]["params"])

        def ours_h():
            k = next(counter)
            J = coulomb_joint(*(ph * (1 + 1e-9 * k)))   # new parameters: nothing cached
            J.logZ
            J.moments()
        # interleaved rounds: on a shared machine the ratio drifts with the load, so the
        # table shows the median round and the range over ROUNDS rounds
        dbl = []
        pairs = []
        for _ in range(ROUNDS):
            th = best(ours_h, 100)
            td = best(lambda: dbl.append(dblquad_logz(tuple(ph), 1e-10)), 3)
            pairs.append((td / th, th, td))
        pairs.sort()
        r, th, td = pairs[len(pairs) // 2]
        label = ("new parameters: logZ + moments() vs dblquad(normalizer, epsrel=1e-10), "
                 if name == SPEED_CASES[0] else "same, ") + f"case {name}"
        if math.isfinite(dbl[0]):
            rows.append((label, th, td, f"{r:.3g} ({pairs[0][0]:.3g}-{pairs[-1][0]:.3g})",
                         ">= 50", r >= 50))
        else:
            print(f"({name}: dblquad overflows; maxforce {_fmt_t(th)})")

    J = coulomb_joint(*p0)
    J.logZ
    rng = np.random.default_rng(1)
    xn = rng.exponential(1.0, 10**6)
    xt = rng.uniform(0, 1, 10**6) * J.slope * xn
    ln, lnn, lt, ltt, lc, s = J.params
    bare = lambda: -(ln * xn + lnn * xn * xn + lt * xt + ltt * xt * xt + lc * xn * xt)
    t_lp = best(lambda: J.logpdf(xn, xt))
    t_bare = best(bare)
    rows.append(("logpdf on 1e6 pairs vs the bare numpy quadratic form", t_lp, t_bare,
                 t_lp / t_bare, "<= 3", t_lp / t_bare <= 3))

    T = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    X = T.rvs(10**6, random_state=2)
    mu = 0.5
    fn, ft = 7.0 * X[:, 0], 7.0 * mu / T.slope * X[:, 1]

    def sums():
        return (fn.sum(), (fn * fn).sum(), ft.sum(), (ft * ft).sum(), (fn * ft).sum())
    t_fit = best(lambda: (log_moments.cache_clear(), mf.fit_joint(fn, ft, mu)), 3)
    t_sum = best(sums)
    rows.append(("fit_joint on 1e6 contacts vs the five sufficient-statistic sums", t_fit, t_sum,
                 t_fit / t_sum, "<= 20", t_fit / t_sum <= 20))
    rvs_times = {}
    from maxforce._jointrvs import WedgeSampler
    rvs_cases = {k: REF[k]["params"] for k in ("basic", "apex", "indefinite", "gauss_inside",
                                               "gauss_outside", "full_quadrant")}
    rvs_cases["slope=1e15"] = (1.0, 0.5, 2.0, 0.3, 0.0, 1e15)
    for name, pr in rvs_cases.items():
        pr = np.array(pr)
        t_all = best(lambda: coulomb_joint(*(pr * (1 + 1e-9 * next(counter)))).rvs(
            10**5, random_state=3), 3)
        t_set = best(lambda: WedgeSampler(tuple(pr * (1 + 1e-9 * next(counter)))), 3)
        rvs_times[name] = (t_all, t_set)
    print(f"| benchmark | maxforce [s] | baseline [s] | ratio (median; range of {ROUNDS} rounds) "
          "| target | met |")
    print("|---|---|---|---|---|---|")
    for name, a, b, r, tgt, ok in rows:
        r = r if isinstance(r, str) else f"{r:.3g}"
        print(f"| {name} | {a:.3g} | {b:.3g} | {r} | {tgt} | {'yes' if ok else 'NO'} |")
    print("\nrvs, 1e5 exact samples of a new distribution including the envelope setup "
          "(setup alone): " + ", ".join(f"{k} {_fmt_t(a)} ({_fmt_t(b)})"
                                        for k, (a, b) in rvs_times.items()))
    print("joint_loglike from sufficient statistics (what an MCMC layer calls), per "
          "parameter row: " + ", ".join(f"{k} row(s) {_fmt_t(t)}" for k, t in loglike_rows())
          + "\n")
    return all(r[-1] for r in rows)


def loglike_rows():
    """Cost per row of joint_loglike for 1, 64 (an emcee ensemble) and 1024 rows."""
    J = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    st = mf.jointfit.JointStats(n=1000, means=(1, 1.35, 1, 1.8, 1.17), unit_n=1.0, unit_t=1.0,
                                slope=J.slope)
    rng = np.random.default_rng(0)
    out = []
    for R in (1, 64, 1024):
        L = np.array(J.params[:5]) * (1 + 0.01 * rng.standard_normal((R, 5)))
        out.append((R, best(lambda: mf.joint_loglike(L, st), 20) / R))
    return out


ORDERS = (4, 8, 16, 32, 64, 128, 256, 1024)
EPSRELS = (1e-4, 1e-6, 1e-8, 1e-10, 1e-12)
MC_NS = (10**3, 10**4, 10**5, 10**6)


def accuracy():
    """Error of log Z against the mpmath reference versus time: maxforce at several angular
    orders (and its default, order=None), dblquad at several epsrel, Monte Carlo with n."""
    out = {}
    print("| case | method | knob | time [s] | abs. error of log Z |")
    print("|---|---|---|---|---|")
    counter = itertools.count()
    for name in ACC_CASES:
        r = REF[name]
        p = tuple(r["params"])
        ref = r["logZ"]
        res = []
        for order in (*ORDERS, None):
            def f():
                next(counter)
                log_moments.cache_clear()
                return coulomb_joint(*p, order=order).logZ
            t = best(f, 50)
            knob = "order=None (default)" if order is None else f"order={order}"
            res.append(("maxforce" if order else "maxforce default", knob, t, abs(f() - ref)))
        for eps in EPSRELS:
            t = best(lambda: dblquad_logz(p, eps), 3)
            res.append(("dblquad", f"epsrel={eps:g}", t, abs(dblquad_logz(p, eps) - ref)))
        for n in MC_NS:
            t = best(lambda: mc_logz(p, n), 3)
            res.append(("Monte Carlo", f"n={n:g}", t, abs(mc_logz(p, n) - ref)))
        for meth, knob, t, e in res:
            print(f"| {name} | {meth} | {knob} | {t:.2e} | {e:.1e} |")
        out[name] = res
    print()
    # the same, compact: one row per method and knob, one column per case
    knobs = [(m, k) for m, k, _, _ in out[ACC_CASES[0]]]
    print("| method | knob | " + " | ".join(ACC_CASES) + " |")
    print("|---|---|" + "---|" * len(ACC_CASES))
    for i, (m, k) in enumerate(knobs):
        cells = []
        for name in ACC_CASES:
            _, _, t, e = out[name][i]
            cells.append(f"{e:.0e} in {_fmt_t(t)}" if math.isfinite(e) else f"fails ({_fmt_t(t)})")
        print(f"| {m} | {k} | " + " | ".join(cells) + " |")
    print()
    return out


def _fmt_t(t):
    return f"{t * 1e6:.0f} us" if t < 1e-3 else (f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s")


# --------------------------------------------------------------------------------------
def figures(acc):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figdir = ROOT / "docs" / "figures"
    figdir.mkdir(parents=True, exist_ok=True)

    # error against time
    fig, axes = plt.subplots(1, len(acc), figsize=(2.9 * len(acc), 3.3), sharey=True)
    for ax, (name, res) in zip(axes, acc.items()):
        for meth, mk in [("maxforce", "o-"), ("dblquad", "s-"), ("Monte Carlo", "^-")]:
            pts = [(t, max(e, 1e-17), k) for m, k, t, e in res if m == meth and np.isfinite(e)]
            if pts:
                ax.loglog([q[0] for q in pts], [q[1] for q in pts], mk, label=meth, ms=3.5)
            if meth == "maxforce":
                for t, e, k in pts:
                    if k.split("=")[1] in ("4", "16", "64", "1024"):
                        ax.annotate(k.split("=")[1], (t, e), fontsize=6, xytext=(2, 2),
                                    textcoords="offset points")
        d = [(t, max(e, 1e-17)) for m, _, t, e in res if m == "maxforce default"]
        ax.loglog(*zip(*d), "*", color="k", ms=9, label="maxforce default")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.axhline(1e-9, color="gray", lw=0.5, ls=":")
    axes[0].set_ylabel("|error of log Z|")
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(figdir / "joint_accuracy.png", dpi=110)
    plt.close(fig)

    # p2 and the coulomb gap at high and low pressure
    apex = REF["apex"]["moments"]
    a_p = REF["apex"]["params"]
    s_apex = a_p[5] * apex["xn"] / apex["xt"]
    m2 = coulomb_joint(*a_p).moments()
    low = (m2["xn2"] / apex["xn"] ** 2, m2["xt2"] / apex["xt"] ** 2,
           m2["xnxt"] / (apex["xn"] * apex["xt"]), s_apex)
    sets = {"high pressure": (1.30, 1.70, 1.10, 3.0), "low pressure": low}
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, (label, mom) in zip(axes[:2], sets.items()):
        J = coulomb_joint.from_moments(*mom)
        xs = np.linspace(1e-3, 3.5, 300)
        ys = np.linspace(0, 3.5, 300)
        XN, XT = np.meshgrid(xs, ys)
        P = J.pdf(XN, XT)
        im = ax.pcolormesh(XN, XT, np.where(P > 0, P, np.nan), shading="auto", cmap="viridis")
        ax.plot(xs, J.slope * xs, "w--", lw=0.8)
        ax.set_xlim(0, 3.5)
        ax.set_ylim(0, 3.5)
        ax.set_xlabel("$x_n$")
        ax.set_ylabel("$x_t$")
        ax.set_title(f"$p_2$, {label}\n" + ", ".join(f"{k}={v:.3g}" for k, v in
                                                     zip(("ln", "lnn", "lt", "ltt", "lc"), J.params)),
                     fontsize=8)
        fig.colorbar(im, ax=ax)
        g = J.coulomb_gap()
        y = np.linspace(-6, 0, 400)
        axes[2].plot(y, g.pdf(y), label=f"{label}: $p_Y(0)$={float(g.pdf(0)):.3f}, slope={J.slope:g}")
    axes[2].set_xlabel("$y = x_t - s\\,x_n$")
    axes[2].set_ylabel("density")
    axes[2].set_title("Coulomb gap (Eq. Py)", fontsize=9)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figdir / "joint_p2_gap.png", dpi=110)
    plt.close(fig)


def paper_lc_table():
    print("| <xn^2> | <xt^2> | <xn xt> | slope | exact lc | paper, solved | paper, printed |")
    print("|---|---|---|---|---|---|---|")
    for mom in [(1.30, 1.70, 1.10, 3.0), (1.35, 1.80, 1.17, 3.2), (1.40, 1.85, 1.20, 3.0),
                (1.60, 1.95, 1.30, 2.0), (1.30, 1.70, 0.95, 3.0), (1.59, 2.0, 1.28, 3.5)]:
        try:
            lc = f"{coulomb_joint.from_moments(*mom).lc:.4f}"
        except mf.NoMaxentSolution:
            lc = "not attainable"
        a = coulomb_joint.paper_lc(*mom[:3])
        b = coulomb_joint.paper_lc(*mom[:3], form="printed")
        print(f"| {mom[0]} | {mom[1]} | {mom[2]} | {mom[3]} | {lc} | {a:.4f} | {b:.4f} |")
    print()


def reference_errors():
    """Largest deviations from the mpmath references (the default method)."""
    print("| case | abs. error of log Z | max rel. error of the moments |")
    print("|---|---|---|")
    for name, r in REF.items():
        log_moments.cache_clear()
        J = coulomb_joint(*r["params"])
        m = J.moments()
        em = max(abs(m[k] - v) / abs(v) for k, v in r["moments"].items())
        print(f"| {name} | {abs(J.logZ - r['logZ']):.1e} | {em:.1e} |")
    print()


def gap_at_zero():
    """p_Y(0) against the edge identity slope p_Y(0) = ln + 2 lnn <xn> + lc <xt>."""
    apex = REF["apex"]["moments"]
    a_p = REF["apex"]["params"]
    m2 = coulomb_joint(*a_p).moments()
    low = (m2["xn2"] / apex["xn"] ** 2, m2["xt2"] / apex["xt"] ** 2,
           m2["xnxt"] / (apex["xn"] * apex["xt"]), a_p[5] * apex["xn"] / apex["xt"])
    print("| moments (<xn^2>, <xt^2>, <xn xt>, slope) | p_Y(0) | (ln + 2 lnn + lc)/slope |")
    print("|---|---|---|")
    for label, mom in [("high pressure (figure)", (1.30, 1.70, 1.10, 3.0)),
                       ("low pressure (figure)", low), ("", (1.35, 1.8, 1.17, 3.2)),
                       ("", (1.4, 1.85, 1.2, 3.0))]:
        J = coulomb_joint.from_moments(*mom)
        ln, lnn, lt, ltt, lc, s = J.params
        txt = ", ".join(f"{v:.4g}" for v in mom)
        print(f"| {label} {txt} | {float(J.coulomb_gap().pdf(0.0)):.6f} | "
              f"{(ln + 2 * lnn + lc) / s:.6f} |")
    print()


def order_fit_table():
    """fit_joint at fixed angular orders on 60,000 contacts (docs/joint.md, Fitting)."""
    T = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    X = T.rvs(60000, random_state=7)
    mu = 0.5
    fn, ft = 7.0 * X[:, 0], 7.0 * mu / T.slope * X[:, 1]
    ref = np.array(list(mf.fit_joint(fn, ft, mu).multipliers.values()))
    print("| order | max rel. change of the multipliers vs default | fit time |\n|---|---|---|")
    for n in (4, 8, 16, 32, None):
        F = mf.fit_joint(fn, ft, mu, order=n)
        e = np.max(np.abs(np.array(list(F.multipliers.values())) / ref - 1))
        t = best(lambda: mf.fit_joint(fn, ft, mu, order=n), 5)
        print(f"| {'None (default)' if n is None else n} | {'-' if n is None else f'{e:.1e}'} "
              f"| {_fmt_t(t)} |")
    print()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--figures", action="store_true")
    a = ap.parse_args()
    ok = speed()
    reference_errors()
    gap_at_zero()
    paper_lc_table()
    order_fit_table()
    acc = accuracy()
    if a.figures:
        figures(acc)
    if a.check and not ok:
        sys.exit(1)


if __name__ == "__main__":
    main()
