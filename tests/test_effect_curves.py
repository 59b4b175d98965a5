"""The residual torque against the state an effect acts through (trms.pipeline.effect_curves):
on a noise-free log with a known pitch drag, the binned residual torque of the model without the
drag is the drag's own torque; effects without a single state say why they have no curve."""

from __future__ import annotations

import numpy as np
import pytest

from trms.model import scenarios
from trms.model.description import default_parameters
from trms.pipeline.effect_curves import effect_curve
from trms.runtime import core


def _log(values: dict[str, float | int | bool]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    sc = scenarios.multisine(duration=40.0, dt=0.01)
    run = core.simulate(sc.t, sc.u, values)
    return sc.t, sc.u, {"psi": run["psi"], "phi": run["phi"]}


def test_pitch_drag_residual_torque_follows_the_drag_curve(built) -> None:
    values = {**default_parameters(), "c_dpsi": 3e-3}
    t, u, measured = _log(values)
    c = effect_curve("pitch_quadratic_drag", "synthetic", t, u, measured, values)
    assert not c.skipped and (c.axis, c.state) == ("psi", "psi_dot")
    # The effect's torque is -c psi_dot |psi_dot| at the log's (smoothed) rates.
    np.testing.assert_allclose(c.curve_y, -3e-3 * c.curve_x * np.abs(c.curve_x), rtol=0.05, atol=2e-6)
    # Noise-free data: the residual torque differs from the drag by the Savitzky-Golay smoothing's
    # bias only (a cubic over 0.2 s; 3.7 % of the largest torque here). A fitted drag twice the
    # true one leaves the residual at half its curve (42 % off): 10 % tells the two apart.
    assert _worst(c) <= 0.1
    doubled = effect_curve("pitch_quadratic_drag", "synthetic", t, u, measured, {**values, "c_dpsi": 6e-3})
    assert _worst(doubled) > 0.3


def _worst(c) -> float:
    """Largest difference of the binned residual from the effect's curve, relative to the curve's peak."""
    expected = np.interp(c.centres, c.curve_x, c.curve_y)
    return float(np.max(np.abs(c.residual - expected)) / np.max(np.abs(c.curve_y)))


@pytest.mark.parametrize("name, values, words", [
    ("input_delay", {"T_d": 0.05}, "rotors or their commands"),
    ("sensor_offset", {"psi_offset": 0.05}, "changes no torque"),
    ("no_such_effect", {}, "not in the effect registry"),
])
def test_effects_without_a_state_curve_say_why(built, name: str, values: dict[str, float], words: str) -> None:
    full = {**default_parameters(), **values}
    t, u, measured = _log(full)
    c = effect_curve(name, "synthetic", t, u, measured, full)
    assert words in c.skipped and c.centres is None
