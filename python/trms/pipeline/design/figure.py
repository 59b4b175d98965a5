"""design.png: both rivals' predicted responses over the designed run, with the noise band.

One panel per compared channel (rival A, rival B, and B refitted to A: what the criterion
measures is the gap between A and the dashed line, against the shaded band of one noise sigma
about A), the angle limits dotted, and a panel of the commands. The conventions of
:mod:`trms.pipeline.figures`: headless matplotlib, units from modelDescription.xml.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from trms.pipeline.figures import DPI, label, panel_grid

COLOURS = ("tab:blue", "tab:orange")


@dataclass(frozen=True)
class Picture:
    """What the plot shows: the run's grid and commands, the compared channels with their noise
    sigmas, the rivals' labels and predictions, B refitted to A (or None), the angle ranges and
    the separations of the design and of the log's own input."""

    t: np.ndarray
    u: np.ndarray
    channels: Sequence[str]
    sigma: np.ndarray
    labels: tuple[str, str]
    predictions: tuple[np.ndarray, np.ndarray]
    refitted: np.ndarray | None
    ranges: Mapping[str, tuple[float, float] | None]
    separation: float
    log_separation: float


def plot(p: Picture) -> bytes:
    """The PNG's bytes."""
    t = p.t
    plt, fig, axes = panel_grid(len(p.channels) + 1, 1, 9.0, 2.4)
    for k, name in enumerate(p.channels):
        ax = axes[k, 0]
        sigma = float(p.sigma[k])
        ya = p.predictions[0][:, k]
        ax.fill_between(t, ya - sigma, ya + sigma, color=COLOURS[0], alpha=0.2, lw=0, label="A ± 1 noise sigma")
        ax.plot(t, ya, color=COLOURS[0], lw=1.0, label=f"A: {p.labels[0]}")
        ax.plot(t, p.predictions[1][:, k], color=COLOURS[1], lw=1.0, label=f"B: {p.labels[1]}")
        if p.refitted is not None:
            ax.plot(t, p.refitted[:, k], color=COLOURS[1], lw=1.0, ls="--", label="B refitted to A")
        for value in p.ranges.get(name) or ():
            ax.axhline(value, color="grey", ls=":", lw=1.0)
        ax.set_ylabel(label(name, name))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    axes[0, 0].set_title(f"designed run: {p.separation:.3g} noise sigmas apart after the refit "
                         f"(the log's own input: {p.log_separation:.3g}); dotted: the angle limits", fontsize="small")
    ax = axes[-1, 0]
    ax.step(t, p.u[:, 0], where="post", label="u_m")
    ax.step(t, p.u[:, 1], where="post", label="u_t")
    ax.set_ylabel(label("command", "u_m"))
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="x-small")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    plt.close(fig)
    return buffer.getvalue()
