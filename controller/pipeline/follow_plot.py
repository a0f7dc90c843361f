"""The picture of a followed path: the captured path (mapped into the arm's workspace) and the
simulated end effector's, from above and from the side, and the tracking error along the path.
Needs matplotlib (the ``plot`` extra), imported only when a plot is asked for. Millimetres in
the error panel, metres elsewhere."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from reachctl.controller.pipeline.follow import FollowOutcome
from reachctl.controller.sim.render import pyplot, save_verdict_figure


def plot_follow(outcome: FollowOutcome, path: str | Path, *, title: str = "") -> Path:
    """Write the plot of ``outcome`` to ``path`` (PNG)."""
    fig = pyplot().figure(figsize=(10, 7))
    top, side = fig.add_subplot(2, 2, 1), fig.add_subplot(2, 2, 2)
    error = fig.add_subplot(2, 1, 2)
    for axis, (i, j), label in ((top, (0, 1), "from above"), (side, (0, 2), "from the side")):
        _paths(axis, outcome, i, j)
        axis.set_title(label, fontsize="medium")
    top.legend(loc="best", fontsize="small")
    error.plot(outcome.times, 1e3 * outcome.tracking_err, color="k")
    error.axhline(
        1e3 * outcome.reach.tolerances.pos, color="tab:red", linestyle=":", label="final tolerance"
    )
    error.set_xlabel("time (s)")
    error.set_ylabel("tracking error (mm)")
    error.grid(alpha=0.3)
    error.legend(loc="upper right", fontsize="small")
    return save_verdict_figure(fig, path, title, outcome.reach.report)


def _paths(axis: Any, outcome: FollowOutcome, i: int, j: int) -> None:
    """The captured and the simulated paths on coordinates ``i`` and ``j``."""
    targets, achieved, missed = outcome.targets, outcome.achieved, ~outcome.reached
    axis.plot(
        targets[:, i],
        targets[:, j],
        "o-",
        color="tab:blue",
        markersize=2.5,
        linewidth=1.0,
        label="captured (mapped)",
    )
    axis.plot(
        achieved[:, i],
        achieved[:, j],
        "-",
        color="tab:orange",
        linewidth=1.5,
        label="simulated end effector",
    )
    if missed.any():
        axis.plot(
            targets[missed, i], targets[missed, j], "x", color="tab:red", label="out of reach"
        )
    axis.set_xlabel("xyz"[i] + " (m)")
    axis.set_ylabel("xyz"[j] + " (m)")
    axis.set_aspect("equal", adjustable="datalim")
    axis.grid(alpha=0.3)
