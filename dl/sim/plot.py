"""Plots of simulation traces (matplotlib, an optional extra).

For follow-the-leader models (variables ``lx, ly, fx, fy``): the leader's and the follower's
paths in the plane, and the distance |l - f| over time against the band ``minfd..maxfd``
(when those names exist).  For a chain (``dl chain N``: ``lx, ly`` and ``fx1, fy1, ...,
fxN, fyN``): every robot's path, and every link's distance |r(k-1) - rk| in its band.
Otherwise: every variable that changes, over time.  The format
(PNG, SVG, PDF) follows the file extension.
"""
from __future__ import annotations

import math
from pathlib import Path

from dl.sim.simulate import Trace

PLOT_EXTRA_MESSAGE = "install the plot extra: pip install -e '.[plot]'"


class PlotUnavailable(RuntimeError):
    pass


def _pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotUnavailable(f"plotting needs matplotlib; {PLOT_EXTRA_MESSAGE}") from None
    return plt


def plot_traces(traces: list[Trace], out: str | Path, title: str = "",
                highlight: Trace | None = None) -> Path:
    """Draw ``traces`` (``highlight`` emphasised, e.g. a counterexample) into ``out``."""
    plt = _pyplot()
    out = Path(out)
    traces = [t for t in traces if t.points]
    if highlight is not None and highlight.points and highlight not in traces:
        traces = traces + [highlight]
    if not traces:
        raise ValueError("nothing to plot: no trace has any state")
    names = set(traces[0].points[0].state)
    robots = chain_robots(names)
    if robots:
        fig = _plot_chain(plt, traces, highlight, robots)
    elif {"lx", "ly", "fx", "fy"} <= names:
        fig = _plot_follow(plt, traces, highlight)
    else:
        fig = _plot_variables(plt, traces, highlight)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fmt = out.suffix.lstrip(".").lower() or "png"
    fig.savefig(out, format=fmt, dpi=120)
    plt.close(fig)
    return out


ZERO_LENGTH = 1e-9      # an ODE segment this short is drawn as a zero-length interval


def zero_length_times(trace: Trace) -> list[float]:
    """The times at which an ODE segment of the run has (about) zero length: the evolution
    could not go on there — the trace of a time-lock (issue 22).  Read from the run's
    choices (the durations it chose), so a replayed trace shows the same marks."""
    out, now = [], 0.0
    for c in trace.choices:
        if c.get("kind") != "ode":
            continue
        d = float(c.get("duration", 0.0))
        if d <= ZERO_LENGTH:
            out.append(now)
        now += d
    return out


def _mark_zero_length(ax, traces) -> None:
    """A red tick on the time axis at every zero-length interval, labelled once."""
    first = True
    for tr in traces:
        for t in zero_length_times(tr):
            ax.axvline(t, color="red", lw=0.8, alpha=0.5, ls=":",
                       label="zero-length interval (time cannot go on)" if first else None)
            first = False


def _series(trace: Trace, key):
    return [p.time for p in trace.points], [key(p.state) for p in trace.points]


def _style(trace: Trace, highlight: Trace | None, i: int):
    if highlight is not None and trace is highlight:
        return {"lw": 2.2, "alpha": 1.0, "zorder": 5}
    return {"lw": 1.0, "alpha": 0.55 if highlight is not None else 0.85, "zorder": 2}


def _plot_follow(plt, traces, highlight):
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.2))
    for i, tr in enumerate(traces):
        st = _style(tr, highlight, i)
        lx = [p.state["lx"] for p in tr.points]
        ly = [p.state["ly"] for p in tr.points]
        fx = [p.state["fx"] for p in tr.points]
        fy = [p.state["fy"] for p in tr.points]
        lab = i == 0 or tr is highlight
        suffix = " (violation)" if tr.violation else ""
        ax1.plot(lx, ly, color="tab:blue", label=("leader" + suffix) if lab else None, **st)
        ax1.plot(fx, fy, color="tab:orange", ls="--",
                 label=("follower" + suffix) if lab else None, **st)
        ax1.plot(lx[:1], ly[:1], "o", color="tab:blue", ms=4)
        ax1.plot(fx[:1], fy[:1], "o", color="tab:orange", ms=4)
        if tr.violation:
            ax1.plot(lx[-1:], ly[-1:], "x", color="red", ms=10, mew=2)
            ax1.plot(fx[-1:], fy[-1:], "x", color="red", ms=10, mew=2)
        ts, ds = _series(tr, lambda s: math.hypot(s["lx"] - s["fx"], s["ly"] - s["fy"]))
        d0 = tr.points[0].state
        if "minfd" in d0 and "maxfd" in d0:
            # distances relative to the band of that run's constants: 0 = minfd, 1 = maxfd
            lo, hi = d0["minfd"], d0["maxfd"]
            rel = [(d - lo) / (hi - lo) if hi != lo else d for d in ds]
            ax2.plot(ts, rel, color="tab:red" if tr.violation else "tab:green",
                     label=(f"run {tr.meta.get('run', i)}" + suffix) if lab else None, **st)
        else:
            ax2.plot(ts, ds, color="tab:red" if tr.violation else "tab:green", **st)
    ax1.set_xlabel("x")
    ax1.set_ylabel("y")
    ax1.set_title("paths in the plane (o = start)")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.legend(loc="best", fontsize=8)
    ax1.grid(alpha=0.3)
    if "minfd" in traces[0].points[0].state and "maxfd" in traces[0].points[0].state:
        ax2.axhspan(0.0, 1.0, color="tab:green", alpha=0.08)
        ax2.axhline(0.0, color="black", lw=1)
        ax2.axhline(1.0, color="black", lw=1)
        ax2.text(0.01, 0.0, " minfd", transform=ax2.get_yaxis_transform(), va="bottom",
                 fontsize=8)
        ax2.text(0.01, 1.0, " maxfd", transform=ax2.get_yaxis_transform(), va="bottom",
                 fontsize=8)
        ax2.set_ylabel("(|l-f| - minfd) / (maxfd - minfd)")
        ax2.set_title("distance in the band minfd..maxfd")
        one = len(traces) == 1 or highlight is not None
        if one:
            tr = highlight or traces[0]
            s0 = tr.points[0].state
            ax2.set_title(f"distance in the band minfd={s0['minfd']:.3g} .. "
                          f"maxfd={s0['maxfd']:.3g}")
    else:
        ax2.set_ylabel("|l - f|")
        ax2.set_title("distance over time")
    ax2.set_xlabel("time")
    ax2.grid(alpha=0.3)
    _mark_zero_length(ax2, [highlight] if highlight is not None else traces)
    ax2.legend(loc="best", fontsize=8)
    return fig


def chain_robots(names) -> list[tuple[str, str, str]]:
    """The robots of a chain model, in chain order, as (x, y, name): the leader ``lx, ly``,
    then followers ``fx1, fy1``, ``fx2, fy2``, ... as long as both names exist.  Empty if
    the state is not a chain's (no ``fx1, fy1``)."""
    if not {"lx", "ly", "fx1", "fy1"} <= set(names):
        return []
    out = [("lx", "ly", "leader")]
    while f"fx{len(out)}" in names and f"fy{len(out)}" in names:
        out.append((f"fx{len(out)}", f"fy{len(out)}", f"f{len(out)}"))
    return out


def _plot_chain(plt, traces, highlight, robots):
    """Every robot's path; every link (robot k-1, robot k) as its distance relative to the
    band, 0 = minfd and 1 = maxfd.  The main run (the highlighted one, else the longest) is drawn
    in one colour per robot and per link, the other runs faintly."""
    fig, (paths, bands) = plt.subplots(1, 2, figsize=(12, 5.2))
    colours = plt.get_cmap("viridis")
    main = highlight or max(traces, key=lambda tr: tr.duration)     # the first, if none moves
    n = len(robots) - 1
    s0 = main.points[0].state
    band = "minfd" in s0 and "maxfd" in s0 and s0["maxfd"] != s0["minfd"]
    for tr in traces:
        is_main = tr is main
        st = _style(tr, highlight, 0) if is_main else {"lw": 0.7, "alpha": 0.3, "zorder": 1}
        ts = [p.time for p in tr.points]
        d0 = tr.points[0].state
        for k, (xv, yv, name) in enumerate(robots):
            c = colours(k / max(n, 1)) if is_main else "tab:gray"
            xs = [p.state[xv] for p in tr.points]
            ys = [p.state[yv] for p in tr.points]
            paths.plot(xs, ys, color=c, label=name if is_main and n <= 12 else None, **st)
            paths.plot(xs[:1], ys[:1], "o", color=c, ms=3 if is_main else 2)
            if tr.violation:
                paths.plot(xs[-1:], ys[-1:], "x", color="red", ms=8, mew=2)
            if k == 0:
                continue
            px, py = robots[k - 1][:2]
            ds = [math.hypot(p.state[px] - p.state[xv], p.state[py] - p.state[yv])
                  for p in tr.points]
            if band:
                lo, hi = d0["minfd"], d0["maxfd"]
                ds = [(d - lo) / (hi - lo) for d in ds]
            bands.plot(ts, ds, color=c, label=f"link {k}" if is_main and n <= 12 else None,
                       **st)
    paths.set_xlabel("x")
    paths.set_ylabel("y")
    paths.set_title(f"{n} follower(s): paths in the plane (o = start)")
    paths.set_aspect("equal", adjustable="datalim")
    paths.grid(alpha=0.3)
    if band:
        bands.axhspan(0.0, 1.0, color="tab:green", alpha=0.08)
        bands.axhline(0.0, color="black", lw=1)
        bands.axhline(1.0, color="black", lw=1)
        bands.set_ylabel("(|r(k-1) - rk| - minfd) / (maxfd - minfd)")
        bands.set_title(f"every link in its band minfd={s0['minfd']:.3g} .. "
                        f"maxfd={s0['maxfd']:.3g}")
    else:
        bands.set_ylabel("|r(k-1) - rk|")
        bands.set_title("every link's distance over time")
    bands.set_xlabel("time")
    _mark_zero_length(bands, [highlight] if highlight is not None else traces)
    bands.grid(alpha=0.3)
    if n <= 12:                      # a legend for 32 robots hides the picture
        paths.legend(loc="best", fontsize=8)
        bands.legend(loc="best", fontsize=8)
    return fig


def _plot_variables(plt, traces, highlight):
    main = highlight or traces[0]
    names = sorted(main.points[0].state)
    changing = [n for n in names
                if len({p.state[n] for p in main.points}) > 1] or names
    changing = changing[:12]
    rows = len(changing)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 1.6 * rows + 0.8), sharex=True, squeeze=False)
    for ax, n in zip(axes[:, 0], changing):
        for i, tr in enumerate(traces):
            if n not in tr.points[0].state:
                continue
            ts, vs = _series(tr, lambda s: s[n])
            ax.plot(ts, vs, color="tab:red" if tr.violation else f"C{i % 10}",
                    **_style(tr, highlight, i))
            if tr.violation:
                ax.plot(ts[-1:], vs[-1:], "x", color="red", ms=8, mew=2)
        ax.set_ylabel(n)
        ax.grid(alpha=0.3)
        _mark_zero_length(ax, [main])
    axes[-1, 0].set_xlabel("time")
    if zero_length_times(main):
        axes[0, 0].legend(loc="best", fontsize=8)
    return fig
