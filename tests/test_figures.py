"""The report's plots take a list of logs: one column of panels per log, units on the axes, the
zoom where the two models differ; drawn from synthetic arrays (no simulation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from trms.pipeline.effect_curves import EffectCurve
from trms.pipeline.figures import ZOOM_SECONDS, LogView, unit, write_figures, zoom_window


def view(label: str, seed: int) -> LogView:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 20.0, 0.01)
    clean = np.column_stack([0.5 * np.sin(t), -1.0 + 0.3 * np.cos(0.7 * t)])
    baseline = clean + 0.003 * np.column_stack([np.sin(3 * t), np.cos(2 * t)])
    u = np.column_stack([np.sign(np.sin(t)), np.zeros_like(t)])  # the tail input constant: no correlation
    return LogView(label, t, ("psi", "phi"), clean + rng.normal(0, 2e-4, clean.shape), baseline, clean, u, 1200)


def test_one_column_of_panels_per_log(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    files = [f["file"] for f in write_figures(one, [view("a", 0)], [], 50)]
    write_figures(two, [view("a", 0), view("b", 1)], [], 50)
    assert files == ["traces.png", "residuals.png", "autocorrelation.png", "crosscorrelation.png"]
    for name in files:
        w1, h1 = Image.open(one / name).size
        w2, h2 = Image.open(two / name).size
        assert h2 == h1 and abs(w2 - 2 * w1) <= 2, name


def test_effects_without_a_curve_are_a_caption_not_a_panel(tmp_path: Path) -> None:
    curves = [EffectCurve("input_delay", "a", skipped="it acts on the rotors or their commands")]
    figures = write_figures(tmp_path, [view("a", 0)], curves, 50)
    assert not (tmp_path / "effects.png").exists()
    assert figures[-1]["file"] == "" and "input_delay on a: it acts on the rotors" in figures[-1]["caption"]


def test_zoom_is_short_at_a_turning_point_where_the_models_differ() -> None:
    v = view("a", 0)
    window = zoom_window(v, 0)
    span = v.t[window.stop - 1] - v.t[window.start]
    assert abs(span - ZOOM_SECONDS) <= v.dt
    centre = v.t[(window.start + window.stop) // 2]
    assert abs(np.cos(centre)) < 0.2  # psi = 0.5 sin t turns where cos t = 0


def test_units_come_from_the_model_description() -> None:
    assert (unit("psi"), unit("omega_m"), unit("c_dpsi"), unit("no_such_variable")) == ("rad", "rad/s",
                                                                                       "N.m.s2/rad2", "")
