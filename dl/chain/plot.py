"""A picture of a simulated chain: every robot's path in the plane, and every link's distance
against its band minfd..maxfd over time (``dl chain N --plot OUT.png``).

The drawing is ``dl simulate``'s (``dl.sim.plot``, which recognises a chain by its variable
names), so ``dl chain 3 --plot`` and ``dl simulate chain3.kyx --plot`` show the same picture.
It reads simulation traces; it proves nothing.  The format (PNG, SVG, PDF) follows the file
extension; matplotlib is the optional ``plot`` extra.
"""
from __future__ import annotations

from pathlib import Path

from dl.sim.plot import PLOT_EXTRA_MESSAGE, PlotUnavailable, chain_robots, plot_traces

__all__ = ["PLOT_EXTRA_MESSAGE", "PlotUnavailable", "plot_chain"]


def plot_chain(trace, n: int, out: str | Path, title: str = "") -> Path:
    """Draw one run of a chain of ``n`` followers into ``out``."""
    if not trace.points:
        raise ValueError("the run has no states to plot")
    found = len(chain_robots(trace.points[0].state)) - 1
    if found != n:
        raise ValueError(f"the run has {found} follower(s), not {n}")
    return plot_traces([trace], out, title=title)
