"""The report's figures (matplotlib, Agg): binned data, never one marker per contact, so a
million contacts draw as fast as a hundred; line styles differ as well as colours, so the
curves stay distinct in grey scale.

Equation numbers in titles are those of Akella, Bandi, Hentschel, Procaccia and Roy, "Force
Distributions in Frictional Granular Media" (the source paper; see :mod:`maxforce.reporting`).
"""
from __future__ import annotations

import functools
import math
import re

import numpy as np

from ._styles import STYLES, current

DATA_GREY = "0.72"
#: the posterior band's colour (Okabe-Ito sky blue: no model's colour, clear of the data grey)
BAND = "#56b4e9"
#: the widest figure, inches: at the saved 100 dpi no wider than the page's 72rem (1152 px)
#: column, so figures are shown at their own size and their 10 pt text reads as 10 pt
PAGE_WIDTH = 11.5
#: the one name of the unit forces and pressures are given in (the data's own: SI for a
#: LIGGGHTS run, the scene's units for maxforce's drivers; the fits are dimensionless)
UNITS = "data units"


_SUP = str.maketrans("0123456789-+", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078"
                     "\u2079\u207b\u207a")
_MATH_POWER = re.compile(r"^\$\\mathdefault\{(?:([^{}]*?)\\times)?10\^\{([-+]?\d+)\}\}\$$")


def plain_power(label: str) -> str:
    """``$\\mathdefault{2\\times10^{-3}}$`` (matplotlib's log tick label) as plain text with
    superscripts, ``2\u00d710\u207b\u00b3``: the same label without a mathtext parse, which was
    about a quarter of a figure's drawing time. Other labels are returned unchanged."""
    m = _MATH_POWER.match(label)
    if m is None:
        return label
    mant, exp = m.groups()
    return (f"{mant}\u00d7" if mant else "") + "10" + exp.translate(_SUP)


@functools.cache
def _plain_log_formatter():
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLogFormatter(LogFormatterSciNotation):
        """matplotlib's log-axis labels (same ticks, same minor-label rule) in plain text."""

        def __call__(self, x, pos=None):
            return plain_power(super().__call__(x, pos))

    # pickled by name (a figure sent to another process to be saved: :func:`saving_in_parallel`)
    PlainLogFormatter.__module__, PlainLogFormatter.__qualname__ = __name__, "PlainLogFormatter"
    return PlainLogFormatter


def __getattr__(name):
    """``PlainLogFormatter`` on first use (it subclasses matplotlib's formatter, imported
    lazily), so that a pickled figure's formatter is found by its name."""
    if name == "PlainLogFormatter":
        return _plain_log_formatter()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: The report's matplotlib style, applied only while a report is drawn (:func:`style`).
#: axes.titley fixed: the title sits at the top of the axes (there are no ticks above
#: them) and matplotlib does not measure every tick label to place it at each draw.
STYLE = {"font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10,
         "legend.fontsize": 8.5, "svg.fonttype": "none", "axes.titley": 1.0}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def style():
    """A context in which figures are drawn and saved in the report's :data:`STYLE`; the
    caller's matplotlib settings are left as they were."""
    return _plt().rc_context(STYLE)


def log_axis(ax, which="y"):
    """Logarithmic ``which`` axis whose tick labels are plain text (:func:`plain_power`)."""
    (ax.set_yscale if which == "y" else ax.set_xscale)("log")
    axis = ax.yaxis if which == "y" else ax.xaxis
    cls = _plain_log_formatter()
    axis.set_major_formatter(cls())
    axis.set_minor_formatter(cls(labelOnlyBase=False))


def unlabelled_minor_marks(fig):
    """Draw each unlabelled set of minor ticks on the log axes of :func:`log_axis` as one
    marker line instead of one matplotlib ``Tick`` (two lines, two texts) per tick.

    The marks are matplotlib's own: positions from the axis's minor locator within the view,
    marker, size, width, colour, side and transform copied from one real minor tick. An axis
    whose minor ticks carry labels (a view of about a decade or less), or a minor grid, keeps
    its ``Tick`` objects. The minor ticks of a log axis spanning six decades were half the
    drawing time of the marginal figure."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullLocator

    cls = _plain_log_formatter()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if not isinstance(axis.get_major_formatter(), cls) or \
                    isinstance(axis.get_minor_locator(), NullLocator):
                continue
            lo, hi = sorted(axis.get_view_interval())
            locs = np.asarray(axis.get_minor_locator()(), float)
            tr = axis.get_transform()
            a, b = tr.transform([lo, hi])
            t = tr.transform(locs)
            locs = locs[(t >= a - 1e-10 * abs(b - a)) & (t <= b + 1e-10 * abs(b - a))]
            if any(axis.get_minor_formatter().format_ticks(locs)):
                continue
            tick = axis.get_minor_ticks(1)[0]
            if tick.gridline.get_visible():
                continue
            for line in (tick.tick1line, tick.tick2line):
                if not line.get_visible():
                    continue
                x0, y0 = line.get_data()
                xy = (locs, np.full(locs.size, y0[0])) if axis is ax.xaxis else \
                    (np.full(locs.size, x0[0]), locs)
                ax.add_artist(Line2D(*xy, transform=line.get_transform(), ls="none",
                                     marker=line.get_marker(), ms=line.get_markersize(),
                                     mew=line.get_markeredgewidth(),
                                     mec=line.get_markeredgecolor(), clip_on=False,
                                     zorder=axis.get_zorder()))
            axis.set_minor_locator(NullLocator())


#: figures saved by other processes while this one draws the next (:func:`saving_in_parallel`)
_SAVER = None
#: seconds a worker may take over one figure (a few at most) before the caller draws it itself
WORKER_TIMEOUT = 120.0
#: ``MAXFORCE_REPORT_WORKERS``: processes that save a report's figures beside the one drawing
#: them (default: one fewer than the cores, at most 3; 0 saves every figure in the caller)
WORKERS_ENV = "MAXFORCE_REPORT_WORKERS"


def _render(fig):
    """``(png, svg)`` bytes of ``fig`` (100 dpi; the SVG without solving the layout again)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    png = buf.getvalue()
    fig.set_layout_engine("none")  # the layout is done: do not solve it again for the SVG
    buf = io.BytesIO()
    fig.savefig(buf, format="svg")
    return png, buf.getvalue()


def _render_pickled(blob, rc):
    """In a worker: the figure pickled as ``blob`` rendered under the report's ``rc``."""
    import pickle

    plt = _plt()
    with plt.rc_context(rc):
        fig = pickle.loads(blob)
        try:
            return _render(fig)
        finally:
            plt.close(fig)


class _Saver:
    """A pool of ``workers`` processes (spawned on the first figure) that render pickled
    figures; a figure goes to it only while a worker is free, else it is saved here, so the
    drawing process never waits on the pool. A figure that cannot be pickled, or a pool that
    cannot start or breaks, is saved here: the files are the same either way."""

    def __init__(self, out, workers):
        self.out, self.workers, self.pool, self.pending = out, workers, None, []
        self.stuck = False

    def submit(self, fig, name):
        import pickle

        self.pending = [p for p in self.pending if not self._done(p)]
        if len(self.pending) >= self.workers:
            return False
        try:
            if self.pool is None:
                import multiprocessing as mp
                from concurrent.futures import ProcessPoolExecutor

                # forked from this process (the drawing thread, between figures): no module
                # imported again, and a script without a __main__ guard is not run again
                self.pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("fork"))
            blob = pickle.dumps(fig)
            fut = self.pool.submit(_render_pickled, blob, _rc())
        except Exception:       # unpicklable artist, no processes here (a daemon), a broken pool
            return False
        self.pending.append((fut, name, blob))
        return True

    def _done(self, p):
        fut, name, blob = p
        if not fut.done():
            return False
        self._write(fut, name, blob)
        return True

    def _write(self, fut, name, blob):
        from ._files import write

        try:
            png, svg = fut.result(timeout=WORKER_TIMEOUT)
        except Exception as e:  # the worker failed or hangs: draw it here from the same pickle
            self.stuck |= isinstance(e, TimeoutError)
            png, svg = _render_pickled(blob, _rc())
        write(self.out, f"{name}.png", png)
        write(self.out, f"{name}.svg", svg)

    def close(self, wait=True):
        try:
            if wait:
                for fut, name, blob in self.pending:
                    self._write(fut, name, blob)
        finally:
            self.pending = []
            if self.pool is not None:
                hard = self.stuck or not wait  # a hung worker (a lock held at the fork) ends here
                if hard:
                    for proc in list(getattr(self.pool, "_processes", {}).values()):
                        proc.kill()
                self.pool.shutdown(wait=not hard, cancel_futures=True)
                self.pool = None


def _rc():
    """The matplotlib settings in force that differ from matplotlib's defaults (the report's
    :data:`STYLE` and the caller's own), for the worker to draw under (not the backend)."""
    import matplotlib

    cur, dflt = matplotlib.rcParams, matplotlib.rcParamsDefault
    return {k: cur[k] for k in cur
            if k not in ("backend", "backend_fallback", "interactive") and cur[k] != dflt.get(k)}


def _workers():
    """Worker processes for :class:`saving_in_parallel`: :data:`WORKERS_ENV`, else one fewer
    than the cores (at most 3); none off Linux (where a process is not forked by default)."""
    import os
    import sys

    v = os.environ.get(WORKERS_ENV)
    if v is not None:
        try:
            return max(0, int(v))
        except ValueError:
            from ..errors import ArgumentError
            raise ArgumentError("report", WORKERS_ENV, v, "a whole number >= 0") from None
    if not sys.platform.startswith("linux"):
        return 0
    return min(3, max(0, (os.cpu_count() or 1) - 1))


class saving_in_parallel:
    """A context in which :func:`save` hands figures to worker processes (:class:`_Saver`,
    :data:`WORKERS_ENV`) and writes their files as they come back; on leaving, every figure
    is written (or, on an error, the pool is stopped)."""

    def __init__(self, out):
        self.out = out

    def __enter__(self):
        global _SAVER
        n = _workers()
        self.saver, self.prev = (_Saver(self.out, n) if n else None), _SAVER
        _SAVER = self.saver
        return self

    def __exit__(self, typ, *exc):
        global _SAVER
        _SAVER = self.prev
        if self.saver is not None:
            self.saver.close(wait=typ is None)
        return False


def save(fig, out, name: str):
    """Write ``name``.png and ``name``.svg into ``out`` (a ``ReportDir`` or a directory:
    atomically, never through a link) and close the figure; inside
    :class:`saving_in_parallel`, by a free worker process when there is one."""
    from ._files import write

    unlabelled_minor_marks(fig)
    if _SAVER is not None and _SAVER.out is out and _SAVER.submit(fig, name):
        _plt().close(fig)
        return
    png, svg = _render(fig)
    write(out, f"{name}.png", png)
    write(out, f"{name}.svg", svg)
    _plt().close(fig)


def display_bins(hist, scale, wmin, lo=0.0):
    """Merge the fine logarithmic bins of a :class:`~maxforce.mapreduce.ForceHistogram` into
    display bins at least ``wmin`` wide in ``x = F/scale``; returns ``(edges, counts)``.
    The zeros go in the first bin, which starts at ``lo`` (the window's lower end)."""
    e = hist.edges() / scale
    c = hist.counts
    edges, counts = [lo], []
    acc = hist.zeros
    for k in range(c.size):
        acc += int(c[k])
        if e[k + 1] - edges[-1] >= wmin or k == c.size - 1:
            edges.append(float(e[k + 1]))
            counts.append(acc)
            acc = 0
    if not counts:
        return np.array([lo, lo + wmin]), np.array([acc])
    return np.array(edges), np.array(counts)


def marginal(fit, hist, xlabel, band=None, styles=None):
    """Histogram of ``x = F/<F>`` on linear and logarithmic axes with the fitted pdf, and a
    PP plot at the histogram's bin edges; the fit drawn in ``styles("maxent")`` (a
    :class:`~maxforce.reporting._styles.StyleMap`; default the report's,
    :func:`~maxforce.reporting._styles.current`). Returns
    ``(fig, max |ECDF - CDF|)``."""
    from ..marginal import maxent_marginal

    plt = _plt()
    # fixed margins (no layout solver) and plain-text labels (no mathtext parser): this figure
    # is drawn for every fit, and matplotlib's layout and text metrics are most of its cost
    colour, dash = (current() if styles is None else styles)("maxent")
    fig, axes = plt.subplots(1, 3, figsize=(PAGE_WIDTH, 3.6))
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.14, top=0.92, wspace=0.3)
    d = maxent_marginal(fit.la, fit.lb)
    t = 0.0 if not fit.threshold else fit.threshold / fit.scale
    u = math.inf if fit.upper is None else fit.upper / fit.scale
    mass = float(d.cdf(u) - d.cdf(t)) if (t > 0 or math.isfinite(u)) else 1.0
    n = hist.n
    xmax = float(hist.edges()[-1] / fit.scale) if hist.counts.size else 1.0
    grid = np.linspace(t, min(xmax, u if math.isfinite(u) else xmax), 400)
    pdf = d.pdf(grid) / mass
    for ax, wmin, logy in ((axes[0], max(0.04, xmax / 60), False), (axes[1], max(0.1, xmax / 30), True)):
        edges, counts = display_bins(hist, fit.scale, wmin, lo=t)
        dens = counts / (n * np.diff(edges))
        ax.stairs(dens, edges, fill=True, color=DATA_GREY, label=f"data, n = {n}")
        if band is not None:
            ax.fill_between(band[0], band[1], band[2], color=BAND, alpha=0.45, lw=0,
                            label="94% posterior band")
        ax.plot(grid, pdf, color=colour, ls=dash, lw=1.6,
                label=f"maxent fit: la = {fit.la:.3g}, lb = {fit.lb:.3g}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("probability density (per unit x)")
        if logy:
            log_axis(ax)
            pos = dens[dens > 0]
            if pos.size:
                ax.set_ylim(0.3 * pos.min(), 3 * max(pos.max(), pdf.max()))
            ax.set_title("log scale: the tail")
        else:
            ax.set_title("linear scale")
        ax.legend(loc="upper right")
    # PP plot at the fine bin edges
    e = hist.edges() / fit.scale
    ecdf = (hist.zeros + np.concatenate(([0], np.cumsum(hist.counts)))) / n
    mcdf = (d.cdf(np.clip(e, t, u)) - d.cdf(t)) / mass
    ax = axes[2]
    ax.plot([0, 1], [0, 1], color="0.45", ls="--", lw=1, label="y = x")
    step = max(1, e.size // 200)  # at most ~200 markers: the plot shows the trend
    ax.plot(mcdf[::step], ecdf[::step], color=colour, ls="none", marker=".", ms=3,
            label="bin edges")
    ax.set_xlabel("model CDF")
    ax.set_ylabel("empirical CDF")
    ax.set_title("PP plot")
    ax.set_aspect("equal")
    ax.legend(loc="lower right")
    return fig, float(np.max(np.abs(ecdf - mcdf))) if e.size else float("nan")


def joint(fit, xn, xt, mu_label, styles=None):
    """The data's density in ``(xn, xt)`` (binned image) under contours of the fitted joint
    on the Coulomb wedge, the Coulomb edge drawn over both; the two marginals and the
    coulomb gap ``y = xt - slope xn``. The fit drawn in ``styles("joint")``; two panels a
    row, :data:`PAGE_WIDTH` wide."""
    plt = _plt()
    d = fit.dist
    colour, dash = (current() if styles is None else styles)("joint")
    fig, axes = plt.subplots(2, 2, figsize=(PAGE_WIDTH, 7.2), constrained_layout=True)
    axes = axes.ravel()
    xmax = float(np.quantile(xn, 0.995)) * 1.05 if xn.size else 3.0
    ymax = min(fit.slope * xmax, float(np.quantile(xt, 0.995)) * 1.1 if xt.size else 1.0)
    ax = axes[0]
    H, ex, ey = np.histogram2d(xn, xt, bins=(80, 60), range=((0, xmax), (0, max(ymax, 1e-9))),
                               density=True)
    m = ax.pcolormesh(ex, ey, np.ma.masked_equal(H.T, 0), cmap="Greys", rasterized=True,
                      zorder=1)
    fig.colorbar(m, ax=ax, label="data density")
    gx, gy = np.meshgrid(np.linspace(1e-3, xmax, 160), np.linspace(0, ymax, 120))
    z = d.pdf(gx, gy)
    finite = z[np.isfinite(z) & (z > 0)]
    if finite.size:
        levels = np.quantile(finite, [0.3, 0.6, 0.8, 0.9, 0.97])
        ax.contour(gx, gy, z, levels=np.unique(levels), colors=colour, linewidths=1, zorder=2)
    # the edge over the contours (which crowd along it when the density peaks there); white
    # under it so it reads on dark bins and on the contour lines
    edge = ([0, xmax], [0, fit.slope * xmax])
    ax.plot(*edge, color="white", lw=3.2, zorder=4, solid_capstyle="butt")
    ax.plot(*edge, color="#0072b2" if colour != "#0072b2" else "#d55e00", ls="--", lw=1.6,
            zorder=5, label=f"Coulomb edge, {mu_label}")
    ax.set_xlim(0, xmax)
    ax.set_ylim(0, ymax)
    ax.set_xlabel("$x_n = F_n/\\langle F_n\\rangle$")
    ax.set_ylabel("$x_t = F_t/\\langle F_t\\rangle$")
    ax.set_title("data (grey) and fitted $p_2$ (contours)")
    ax.legend(loc="upper left")
    for ax, vals, which, lab in ((axes[1], xn, "n", "$x_n$"), (axes[2], xt, "t", "$x_t$")):
        hi = float(np.quantile(vals, 0.999)) if vals.size else 1.0
        ax.hist(vals, bins=50, range=(0, hi), density=True, color=DATA_GREY, label="data")
        g = np.linspace(1e-4, hi, 200)
        ax.plot(g, d.marginal(which).pdf(g), color=colour, ls=dash, lw=1.5,
                label="joint's marginal")
        ax.set_xlabel(lab + " (dimensionless)")
        ax.set_ylabel("probability density")
        ax.set_title(f"marginal of {lab}")
        ax.legend(loc="upper right")
    ax = axes[3]
    y = xt - fit.slope * xn
    lo = float(np.quantile(y, 0.005)) if y.size else -3.0
    ax.hist(y, bins=50, range=(lo, 0), density=True, color=DATA_GREY, label="data")
    g = np.linspace(lo, -1e-9, 200)
    ax.plot(g, d.coulomb_gap().pdf(g), color=colour, ls=dash, lw=1.5,
            label="fitted joint")
    log_axis(ax)
    ax.set_xlabel("$y = x_t - s\\, x_n$ (units of $\\langle F_t\\rangle$)")
    ax.set_ylabel("probability density")
    ax.set_title("coulomb gap (Eq. (34))")
    ax.legend(loc="upper left")
    return fig


def data(rows):
    """Contacts per snapshot and, where known, the pressure."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), constrained_layout=True)
    from matplotlib.ticker import MaxNLocator

    k = np.arange(1, len(rows) + 1)   # numbered as the Data table counts them
    for ax in axes:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0].bar(k, [r["used"] for r in rows], color=DATA_GREY, edgecolor="k", lw=0.5)
    axes[0].set_xlabel("snapshot (file order)")
    axes[0].set_ylabel("contacts used")
    axes[0].set_title("contacts per snapshot")
    p = np.array([np.nan if r["pressure"] is None else r["pressure"] for r in rows])
    axes[1].plot(k, p, color=STYLES[0][0], marker="o", ls="-")
    axes[1].set_xlabel("snapshot (file order)")
    axes[1].set_ylabel(f"pressure P ({UNITS})")
    axes[1].set_title("pressure per snapshot")
    return fig


def simulation(stages, slips):
    """Pressure, residual and packing fraction per stage; ``N_s(P)`` on decompression."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(PAGE_WIDTH, 6.6), constrained_layout=True)
    axes = axes.ravel()
    k = np.arange(len(stages["target"]))
    axes[0].plot(k, stages["target"], color=STYLES[1][0], ls=STYLES[1][1], marker="x",
                 label="target")
    axes[0].plot(k, stages["pressure_walls"], color=STYLES[0][0], marker="o", ls="-",
                 label="measured (walls)")
    log_axis(axes[0])
    axes[0].set_xlabel("stage")
    axes[0].set_ylabel(f"pressure P ({UNITS})")
    axes[0].set_title("pressure per stage")
    axes[0].legend()
    axes[1].plot(k, stages["residual"], color=STYLES[0][0], marker="o")
    log_axis(axes[1])
    axes[1].set_xlabel("stage")
    axes[1].set_ylabel("RMS net force / <Fn>")
    axes[1].set_title("residual at the static state")
    axes[2].plot(k, stages["phi"], color=STYLES[0][0], marker="o")
    axes[2].set_xlabel("stage")
    axes[2].set_ylabel("packing fraction phi")
    axes[2].set_title("packing fraction")
    ax = axes[3]
    if slips is not None:
        P, ns, se = slips
        if se is not None and np.all(np.isfinite(se)):
            ax.errorbar(P, ns, yerr=se, color=STYLES[0][0], marker="o", capsize=3,
                        label="mean ± s.e.")
            ax.legend()
        else:
            ax.plot(P, ns, color=STYLES[0][0], marker="o")
        log_axis(ax, "x")
        ax.invert_xaxis()
        ax.set_xlabel(f"pressure P ({UNITS}), decompressing")
        ax.set_ylabel("$N_s(P)$: slips since $P_{max}$")
        ax.set_title("slips on decompression (Eq. (35))")
    else:
        ax.set_axis_off()
        ax.text(0.5, 0.5, "slips not measured", ha="center", va="center")
    return fig


def pressures(series):
    """The multipliers against pressure, one line per force component:
    ``series[name] = (P, la, la_se, lb, lb_se)`` (arrays)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
    for ax, col, sym in ((axes[0], 1, "la"), (axes[1], 3, "lb")):
        for (name, v), (c, ls) in zip(series.items(), STYLES):
            ax.errorbar(v[0], v[col], yerr=v[col + 1], color=c, ls=ls, marker="os^v"[len(ax.lines) % 4],
                        capsize=3, label=name)
        log_axis(ax, "x")
        ax.set_xlabel(f"pressure P ({UNITS})")
        ax.set_ylabel(f"{sym} (dimensionless)")
        ax.set_title(f"{sym} against pressure")
        ax.legend()
    return fig


def comparison(forms, hist, scale, xlabel, styles=None):
    """Every compared form's pdf on one plot, over the data's histogram when known; each form
    ``(name, dist)`` in ``styles(name)`` (the report's :class:`~maxforce.reporting._styles.StyleMap`:
    a form keeps its colour and dash in every comparison of a report, whatever its rank)."""
    plt = _plt()
    styles = current() if styles is None else styles
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    xmax = 4.0
    if hist is not None and hist.counts.size:
        xmax = float(hist.edges()[-1] / scale)
        edges, counts = display_bins(hist, scale, max(0.04, xmax / 60))
        ax.stairs(counts / (hist.n * np.diff(edges)), edges, fill=True, color=DATA_GREY,
                  label="data")
    g = np.linspace(1e-4, xmax, 400)
    for name, dist in forms:
        c, ls = styles(name)
        ax.plot(g, dist.pdf(g), color=c, ls=ls, lw=1.5, label=name)
    log_axis(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("probability density")
    ax.set_title("compared forms")
    ax.legend()
    return fig


def restyle(fig, size=None):
    """Titles, axis labels and tick labels of every axes of ``fig`` at the report's font size
    (``STYLE["font.size"]``; ticks one point smaller): for figures drawn by another library
    (arviz scales its text to its own figure size, too small or too large at the page's)."""
    size = STYLE["font.size"] if size is None else size
    for ax in fig.axes:
        ax.title.set_fontsize(size)
        ax.xaxis.label.set_fontsize(size)
        ax.yaxis.label.set_fontsize(size)
        ax.tick_params(labelsize=size - 1)
    return fig


def trace(idata, names):
    """arviz's trace plot (posterior density and trace per parameter) on a figure sized for
    the page: :data:`PAGE_WIDTH` wide, 1.9 inches a parameter, each row's title clear of the
    tick labels above it."""
    import arviz as az

    plt = _plt()
    n = len(names)
    h = 0.45 + 1.9 * n
    fig, axes = plt.subplots(n, 2, figsize=(PAGE_WIDTH, h), squeeze=False)
    # fixed margins (no layout solver: it was half the drawing time): each row 1.9 in, of
    # which 0.5 in between rows for the tick labels below and the title above
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.3 / h, top=1 - 0.3 / h, wspace=0.16,
                        hspace=0.5 / 1.4)
    az.plot_trace(idata, var_names=names, compact=True, axes=axes,
                  figsize=fig.get_size_inches())
    return restyle(fig)


def pair(idata, names):
    """arviz's pair plot of the posterior draws (hexbin, marginals on the diagonal), 2.6
    inches a parameter (at most :data:`PAGE_WIDTH`): every label readable at the shown
    size."""
    import arviz as az

    plt = _plt()
    n = len(names)
    side = min(PAGE_WIDTH, 0.6 + 2.6 * n)
    fig, axes = plt.subplots(n, n, figsize=(side, side), squeeze=False)
    m = 0.6 / side   # room for the outer tick and axis labels; no layout solver
    fig.subplots_adjust(left=m, bottom=m, right=0.99, top=0.99, wspace=0.1, hspace=0.1)
    az.plot_pair(idata, var_names=names, kind="hexbin", marginals=True, ax=axes,
                 figsize=(side, side), textsize=STYLE["font.size"])
    return restyle(fig)
