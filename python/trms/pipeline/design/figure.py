"""design.png: both rivals' predicted responses over the designed run, with the noise band.

One panel per compared channel (rival A, rival B, and B refitted to A: what the criterion
measures is the gap between A and the dashed line, against the shaded band of one noise sigma
about A), the angle limits dotted, and a panel of the commands. The conventions of
:mod:`trms.pipeline.figures`: headless matplotlib, units from modelDescription.xml.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np

from trms.pipeline.design.criterion import outputs, rest_state, run
from trms.pipeline.figures import DPI, _grid, label

if TYPE_CHECKING:
    from trms.pipeline.design.plan import Design

COLOURS = ("tab:blue", "tab:orange")


def _refitted(d: Design) -> np.ndarray | None:
    """B refitted to A's prediction (the criterion's first direction), from A's start."""
    a, b = d.context.rivals
    if d.best.refits is None:
        return None
    values = {**b.values, **d.best.refits[0].values}
    return outputs(run(values, rest_state(a.values), d.family.t, d.best.u), d.context.channels)


def plot(d: Design) -> bytes:
    """The PNG's bytes."""
    channels = d.context.channels
    t = d.family.t
    a, b = d.context.rivals
    plt, fig, axes = _grid(len(channels) + 1, 1, 9.0, 2.4)
    refitted = _refitted(d)
    for k, name in enumerate(channels):
        ax = axes[k, 0]
        sigma = float(d.context.sigma[k])
        ya = d.best.predictions[0][:, k]
        ax.fill_between(t, ya - sigma, ya + sigma, color=COLOURS[0], alpha=0.2, lw=0, label="A ± 1 noise sigma")
        ax.plot(t, ya, color=COLOURS[0], lw=1.0, label=f"A: {a.label}")
        ax.plot(t, d.best.predictions[1][:, k], color=COLOURS[1], lw=1.0, label=f"B: {b.label}")
        if refitted is not None:
            ax.plot(t, refitted[:, k], color=COLOURS[1], lw=1.0, ls="--", label="B refitted to A")
        limit = {"psi": d.limits.pitch, "phi": d.limits.yaw}.get(name)
        for value in limit or ():
            ax.axhline(value, color="grey", ls=":", lw=1.0)
        ax.set_ylabel(label(name, name))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    axes[0, 0].set_title(f"designed run: {d.separation:.3g} noise sigmas apart after the refit "
                         f"(the log's own input: {d.log_separation:.3g})", fontsize="small")
    ax = axes[-1, 0]
    ax.step(t, d.best.u[:, 0], where="post", label="u_m")
    ax.step(t, d.best.u[:, 1], where="post", label="u_t")
    ax.set_ylabel(label("command", "u_m"))
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="x-small")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    plt.close(fig)
    return buffer.getvalue()
