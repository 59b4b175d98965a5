"""The PNG plots of a ``trms diagnose`` report (matplotlib, headless).

Every plotting function takes a list of logs (:class:`LogView`), one column of panels per log,
so a report over several logs uses the same functions. Every axis carries its unit (from
``modelDescription.xml``), every plot against time shades the held-out segment and marks where
it starts, and correlations are plotted against the lag in seconds with their 95 % bands, as
MATLAB's ``resid`` shows them.
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.identify.diagnostics import autocorrelation, confidence_band, cross_correlation_curve
from trms.model.description import INPUT_NAMES, variable
from trms.pipeline.effect_curves import EffectCurve

COLOURS = {"measured": "black", "baseline": "tab:orange", "augmented": "tab:blue"}
STYLES: dict[str, dict[str, object]] = {"measured": {"lw": 0.7, "alpha": 0.8}, "baseline": {"lw": 1.2, "ls": "--"},
                                        "augmented": {"lw": 1.0}}
HOLDOUT_SHADE: dict[str, object] = {"color": "grey", "alpha": 0.12, "lw": 0}
#: The zoom spans this long around a turning point (the slowest tenth of the measured trace's slope).
ZOOM_SECONDS = 0.3
TURNING_QUANTILE = 0.1
DPI = 90


@dataclass(frozen=True)
class LogView:
    """What the plots need of one diagnosed log."""

    label: str
    t: np.ndarray
    channels: tuple[str, ...]
    measured: np.ndarray  # (n, channels)
    baseline: np.ndarray
    augmented: np.ndarray
    u: np.ndarray  # (n, 2): INPUT_NAMES
    boundary: int  # first held-out sample

    @property
    def holdout(self) -> slice:
        return slice(self.boundary, self.t.size)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def unit(name: str) -> str:
    """The unit of a model variable as modelDescription.xml declares it ('' when it has none)."""
    try:
        return variable(name).unit or ""
    except KeyError:
        return ""


def label(text: str, name: str) -> str:
    u = unit(name)
    return f"{text} [{u}]" if u else text


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Fixed margins around and between panels [in]: matplotlib's constrained layout measured every
#: line's extent and took half of the report's plotting time.
MARGIN = {"left": 0.9, "right": 0.15, "bottom": 0.5, "top": 0.3, "between_x": 1.1, "between_y": 0.75}


def panel_grid(rows: int, cols: int, width: float, height: float):
    """A figure of rows x cols panels, each ``width`` x ``height`` inches with its margins."""
    plt = _pyplot()
    w, h = width * cols, height * rows
    m = MARGIN
    inner_w = (w - m["left"] - m["right"] - (cols - 1) * m["between_x"]) / cols
    inner_h = (h - m["bottom"] - m["top"] - (rows - 1) * m["between_y"]) / rows
    fig, axes = plt.subplots(rows, cols, figsize=(w, h), squeeze=False, gridspec_kw={
        "left": m["left"] / w, "right": 1 - m["right"] / w, "bottom": m["bottom"] / h, "top": 1 - m["top"] / h,
        "wspace": m["between_x"] / inner_w, "hspace": m["between_y"] / inner_h})
    return plt, fig, axes


def _save(plt, fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _held_out(ax, view: LogView) -> None:
    start = float(view.t[view.boundary])
    ax.axvspan(start, float(view.t[-1]), **HOLDOUT_SHADE)
    ax.axvline(start, color="grey", ls=":", lw=1.0)


def zoom_window(view: LogView, k: int) -> slice:
    """ZOOM_SECONDS around the turning point of the measured channel k where baseline and augmented
    differ most: there the trace moves slowly, so a difference far below its range still shows."""
    diff = np.abs(view.baseline[:, k] - view.augmented[:, k])
    slope = np.abs(np.gradient(view.measured[:, k]))
    calm = slope <= np.quantile(slope, TURNING_QUANTILE)
    centre = int(np.argmax(np.where(calm, diff, -1.0)))
    half = max(round(ZOOM_SECONDS / (2 * view.dt)), 2)
    start = min(max(centre - half, 0), max(diff.size - 2 * half - 1, 0))
    return slice(start, min(start + 2 * half + 1, diff.size))


def plot_traces(path: Path, views: Sequence[LogView]) -> None:
    """Per channel: the whole log (held-out segment shaded) and a zoom on where the two models differ most."""
    rows = max(len(v.channels) for v in views)
    plt, fig, axes = panel_grid(rows, 2 * len(views), 4.6, 2.6)
    for col, view in enumerate(views):
        for k, name in enumerate(view.channels):
            whole, zoom = axes[k, 2 * col], axes[k, 2 * col + 1]
            window = zoom_window(view, k)
            for ax, sl in ((whole, slice(None)), (zoom, window)):
                for key, y in (("measured", view.measured), ("baseline", view.baseline),
                               ("augmented", view.augmented)):
                    style = {**STYLES[key], **({"marker": ".", "ls": "none"} if ax is zoom and key == "measured" else {})}
                    ax.plot(view.t[sl], y[sl, k], color=COLOURS[key], label=key, **style)
                ax.set_xlabel("time [s]")
                ax.grid(True, alpha=0.3)
            _held_out(whole, view)
            whole.axvline(float(view.t[(window.start + window.stop) // 2]), color="tab:green", lw=1.5, alpha=0.6)
            if window.start <= view.boundary < window.stop:
                zoom.axvline(float(view.t[view.boundary]), color="grey", ls=":", lw=1.0)
            whole.set_ylabel(label(name, name))
            whole.set_title(f"{view.label}: {name} (shaded: held out; green line: zoom)", fontsize="small")
            zoom.set_title(f"zoom: {view.t[window.start]:.2f}-{view.t[window.stop - 1]:.2f} s", fontsize="small")
            zoom.set_ylabel(label(name, name))
            zoom.legend(loc="best", fontsize="x-small")
    _save(plt, fig, path)


def plot_residuals(path: Path, views: Sequence[LogView]) -> None:
    """Residual (measured - model) of the baseline and the augmented model against time."""
    rows = max(len(v.channels) for v in views)
    plt, fig, axes = panel_grid(rows, len(views), 9.0, 2.4)
    for col, view in enumerate(views):
        for k, name in enumerate(view.channels):
            ax = axes[k, col]
            ax.plot(view.t, view.measured[:, k] - view.baseline[:, k], color=COLOURS["baseline"], lw=0.8,
                    label="baseline (before)")
            ax.plot(view.t, view.measured[:, k] - view.augmented[:, k], color=COLOURS["augmented"], lw=0.8,
                    label="augmented (after)")
            _held_out(ax, view)
            ax.set_ylabel(label(f"residual {name}", name))
            ax.set_xlabel("time [s]  (shaded: held out)")
            ax.set_title(view.label, fontsize="small")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper left", fontsize="x-small")
    _save(plt, fig, path)


def _lag_band(ax, band: float) -> None:
    ax.axhspan(-band, band, color="grey", alpha=0.25, lw=0, label="95 % band")
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_xlabel("lag [s]")
    ax.grid(True, alpha=0.3)


def plot_autocorrelation(path: Path, views: Sequence[LogView], max_lag: int) -> None:
    """Normalised autocorrelation of the held-out residual, before and after, with the 95 % band of white noise."""
    rows = max(len(v.channels) for v in views)
    plt, fig, axes = panel_grid(rows, len(views), 9.0, 2.4)
    for col, view in enumerate(views):
        hold = view.holdout
        lags = min(max_lag, view.t[hold].size - 2)
        for k, name in enumerate(view.channels):
            ax = axes[k, col]
            for key, pred in (("baseline", view.baseline), ("augmented", view.augmented)):
                e = (view.measured - pred)[hold, k]
                ax.plot(np.arange(lags + 1) * view.dt, autocorrelation(e - e.mean(), lags), color=COLOURS[key],
                        lw=0.9, label=key)
            _lag_band(ax, confidence_band(view.t[hold].size))
            ax.set_ylabel(f"autocorrelation {name}")
            ax.set_title(f"{view.label}: held-out residual", fontsize="small")
            ax.legend(loc="upper right", fontsize="x-small")
    _save(plt, fig, path)


def plot_crosscorrelation(path: Path, views: Sequence[LogView], max_lag: int) -> None:
    """Cross-correlation of each channel's held-out residual with each input, before and after,
    with the 95 % band of the augmented residual (Bartlett's, valid for coloured residuals)."""
    rows = max(len(v.channels) for v in views)
    plt, fig, axes = panel_grid(rows, len(INPUT_NAMES) * len(views), 4.6, 2.4)
    for col, view in enumerate(views):
        hold = view.holdout
        lags = min(max_lag, view.t[hold].size // 4)
        for k, name in enumerate(view.channels):
            for j, inp in enumerate(INPUT_NAMES):
                ax = axes[k, len(INPUT_NAMES) * col + j]
                band = None
                for key, pred in (("baseline", view.baseline), ("augmented", view.augmented)):
                    cc = cross_correlation_curve((view.measured - pred)[hold, k], view.u[hold, j], lags, name=inp)
                    if cc is not None:
                        ax.plot(cc.lags * view.dt, cc.ccf, color=COLOURS[key], lw=0.9, label=key)
                        band = cc.band
                if band is None:
                    ax.text(0.5, 0.5, f"{inp} is constant: nothing to correlate", ha="center", va="center",
                            transform=ax.transAxes, fontsize="small")
                    band = 0.0
                _lag_band(ax, band)
                ax.set_ylabel(f"corr({name}, {inp})")
                ax.set_title(f"{view.label}: residual {name} vs input {inp}", fontsize="small")
                ax.legend(loc="upper right", fontsize="x-small")
    _save(plt, fig, path)


def plot_effect_curves(path: Path, curves: Sequence[EffectCurve]) -> None:
    """One panel per (effect, log) with a curve: binned residual torque (mean +- standard error)
    against the state, and the fitted effect's torque."""
    drawn = [c for c in curves if not c.skipped]
    plt, fig, axes = panel_grid(1, len(drawn), 5.5, 3.4)
    for ax, c in zip(axes[0], drawn):
        ax.errorbar(c.centres, c.residual, yerr=c.stderr, fmt="o", ms=4, color=COLOURS["baseline"], capsize=2,
                    label="residual torque, binned (mean ± SE)")
        ax.plot(c.curve_x, c.curve_y, color=COLOURS["augmented"], lw=1.5, label=f"fitted {c.effect}")
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_xlabel(label(c.state, c.state))
        ax.set_ylabel(f"torque on {c.axis} [N.m]")
        ax.set_title(f"{c.log}: {c.effect}", fontsize="small")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    _save(plt, fig, path)


def _skipped_note(curves: Sequence[EffectCurve]) -> str:
    return " ".join(f"No curve for {c.effect} on {c.log}: {c.skipped}." for c in curves if c.skipped)


def plots(folder: Path, views: Sequence[LogView], curves: Sequence[EffectCurve],
          max_lag: int) -> list[tuple[Callable[..., None], tuple]]:
    """Every plot of the report into ``folder``, as (function, arguments), the costliest first."""
    drawn = [c for c in curves if not c.skipped]
    return [(plot_traces, (folder / "traces.png", views)),
            (plot_crosscorrelation, (folder / "crosscorrelation.png", views, max_lag)),
            (plot_residuals, (folder / "residuals.png", views)),
            (plot_autocorrelation, (folder / "autocorrelation.png", views, max_lag)),
            *([(plot_effect_curves, (folder / "effects.png", drawn))] if drawn else [])]


def entries(views: Sequence[LogView], curves: Sequence[EffectCurve], max_lag: int) -> list[dict[str, str]]:
    """One entry (file, title, caption) per plot :func:`plots` writes, in the report's order."""
    lag_s = max_lag * views[0].dt
    figures = [
        {"file": "traces.png", "title": "Measured, baseline and augmented traces",
         "caption": "Left: the whole log, the held-out segment shaded (its start dotted). Right: a zoom on "
                    f"{ZOOM_SECONDS:g} s at the turning point where baseline and augmented differ most (the green line on "
                    "the left; measured samples as dots)."},
        {"file": "residuals.png", "title": "Residual before and after",
         "caption": "Measured minus model, for the baseline (before) and the augmented model (after); "
                    "the held-out segment shaded."},
        {"file": "autocorrelation.png", "title": "Residual autocorrelation",
         "caption": f"Held-out residual, lags 0 to {lag_s:.3g} s; grey: the 95 % band of white noise (±1.96/√N). "
                    "An after curve inside the band is what a complete model leaves."},
        {"file": "crosscorrelation.png", "title": "Input-residual cross-correlation",
         "caption": f"Held-out residual against each input, lags ±{lag_s:.3g} s (positive: the input leads); grey: the "
                    "95 % band of the augmented residual by Bartlett's formula (valid for a coloured residual)."},
    ]
    if any(not c.skipped for c in curves):
        figures.append({"file": "effects.png", "title": "Residual torque against the state each effect acts through",
                        "caption": "Orange: the residual torque of the final model with the effect switched off, in "
                                   "equal-count bins of the state (mean ± standard error; from the second derivative "
                                   "of the smoothed angles). Blue: the fitted effect's torque at the log's states. "
                                   + _skipped_note(curves)})
    elif curves:
        figures.append({"file": "", "title": "Residual torque against the state", "caption": _skipped_note(curves)})
    return figures


@contextmanager
def drawing(jobs: int) -> Iterator[Executor | None]:
    """Where the plots are drawn: in this process (``jobs`` 1, None), or on a pool of ``jobs``
    processes, so that they are drawn beside each other and beside the caller's other work (the
    augmented FMU's check). matplotlib is imported first, so that forked workers inherit it."""
    if jobs <= 1:
        yield None
        return
    _pyplot()
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        yield pool


def start_figures(folder: Path, views: Sequence[LogView], curves: Sequence[EffectCurve], max_lag: int,
                  pool: Executor | None = None) -> Callable[[], list[dict[str, str]]]:
    """Start every plot of the report (:func:`plots`) on ``pool`` (None: draw them now); the
    returned function waits for them and gives their entries (:func:`entries`)."""
    tasks = plots(folder, views, curves, max_lag)
    if pool is None:
        for fn, args in tasks:
            fn(*args)
        return lambda: entries(views, curves, max_lag)
    futures = [pool.submit(fn, *args) for fn, args in tasks]

    def finish() -> list[dict[str, str]]:
        for f in futures:
            f.result()
        return entries(views, curves, max_lag)

    return finish


def write_figures(folder: Path, views: Sequence[LogView], curves: Sequence[EffectCurve],
                  max_lag: int) -> list[dict[str, str]]:
    """Every plot of the report into ``folder``, in this process; one entry (file, title, caption) per plot."""
    return start_figures(folder, views, curves, max_lag)()
