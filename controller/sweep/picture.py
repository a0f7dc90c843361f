"""The picture of a workspace map: slices of the grid, each point coloured by the
manipulability of its IK answer, points not reached in grey, validated reaches that fail
crossed out; one colour bar. Needs matplotlib (the ``plot`` extra)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.sim.render import DPI, pyplot, save_figure
from reachctl.controller.sweep.workspace import WorkspaceMap

UNREACHED = (0.85, 0.85, 0.85)
"""The colour of a point IK did not reach."""
MAX_SLICES = 6


def slice_axis(shape: tuple[int, ...]) -> int:
    """The axis the picture cuts along: the first with a single value, else z."""
    return next((k for k, n in enumerate(shape) if n == 1), 2)


def map_figure(wmap: WorkspaceMap, title: str) -> Any:
    """The figure of ``wmap``: up to MAX_SLICES slices side by side and a colour bar."""
    plt = pyplot()
    shape = tuple(int(n) for n in wmap.shape)
    cut = slice_axis(shape)
    rows, cols = [k for k in range(3) if k != cut]
    coords = [np.unique(wmap.points[:, k]) for k in range(3)]
    layers = np.unique(np.linspace(0, shape[cut] - 1, min(shape[cut], MAX_SLICES)).round())
    value = np.where(wmap.reached, wmap.manipulability, np.nan).reshape(shape)
    failed = np.zeros(len(wmap.points), bool)
    if wmap.outcome is not None:
        failed = wmap.reached & (wmap.outcome != "pass")
    failed_grid = failed.reshape(shape)
    top = np.nanmax(value) if np.any(np.isfinite(value)) else 1.0
    cmap = plt.get_cmap("viridis").with_extremes(bad=UNREACHED)
    fig, axes = plt.subplots(
        1,
        len(layers),
        figsize=(3.4 * len(layers) + 1.4, 3.9),
        squeeze=False,
        dpi=DPI,
        layout="constrained",
    )
    names = "xyz"
    image = None
    for ax, layer in zip(axes[0], layers.astype(int)):
        index: list[Any] = [slice(None)] * 3
        index[cut] = layer
        grid = value[tuple(index)]  # (rows, cols): the two other axes in order
        a, b = coords[rows], coords[cols]
        half_a = 0.5 * (a[1] - a[0]) if len(a) > 1 else 0.01
        half_b = 0.5 * (b[1] - b[0]) if len(b) > 1 else 0.01
        image = ax.imshow(
            grid.T,
            origin="lower",
            extent=(a[0] - half_a, a[-1] + half_a, b[0] - half_b, b[-1] + half_b),
            cmap=cmap,
            vmin=0.0,
            vmax=top,
            interpolation="nearest",
        )
        ia, ib = np.nonzero(failed_grid[tuple(index)])
        if ia.size:
            ax.plot(a[ia], b[ib], "x", color="tab:red", markersize=3.5, label="validation fails")
        ax.set_xlabel(f"{names[rows]} (m)")
        if ax is axes[0][0]:
            ax.set_ylabel(f"{names[cols]} (m)")
        ax.set_title(f"{names[cut]} = {coords[cut][layer]:.3f} m", fontsize="small")
        ax.set_aspect("equal")
    bar = fig.colorbar(image, ax=list(axes[0]), shrink=0.9)
    bar.set_label("manipulability √det(J Jᵀ)  (grey: not reached)")
    if failed.any():
        fig.legend(*axes[0][0].get_legend_handles_labels(), loc="upper left", fontsize="small")
    fig.suptitle(title)
    return fig


def save_map_picture(wmap: WorkspaceMap, path: Path, title: str) -> None:
    """Write the figure of ``wmap`` to ``path`` (PNG)."""
    fig = map_figure(wmap, title)
    try:
        save_figure(fig, path)
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror or exc}") from None
