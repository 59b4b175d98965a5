"""PNG plots of simulated and measured traces (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np


def _figure(rows: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(rows, 1, figsize=(9, 2.2 * rows), sharex=True, constrained_layout=True)


def save_traces(path: Path, title: str, t: np.ndarray, u: np.ndarray,
                traces: Mapping[str, Mapping[str, np.ndarray]]) -> Path:
    """One panel per signal (pitch, yaw, rotor speeds, inputs); one line per source in traces."""
    fig, axes = _figure(4)
    panels = [("psi", "pitch psi [deg]", np.degrees), ("phi", "yaw phi [deg]", np.degrees)]
    for ax, (name, label, conv) in zip(axes, panels):
        for source, y in traces.items():
            ax.plot(t, conv(y[name]), label=source)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    first = next(iter(traces.values()))
    axes[2].plot(t, first["omega_m"], label="omega_m")
    axes[2].plot(t, first["omega_t"], label="omega_t")
    axes[2].set_ylabel("rotor speed [rad/s]")
    axes[3].plot(t, u[:, 0], label="u_m")
    axes[3].plot(t, u[:, 1], label="u_t")
    axes[3].set_ylabel("input [V]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize="small")
    axes[0].set_title(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
