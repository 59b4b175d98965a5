"""Discovery on short logs: the weak form's test functions narrow to the fit segment, and where
the weak form is still undetermined every candidate gets its output-error fit, with a note."""

from __future__ import annotations

import math

import pytest

from trms.data.logs import ExperimentConfig, Log
from trms.data.synth import SynthSpec, synthesize
from trms.identify.discovery import discover
from trms.identify.discovery.weakform import (
    MIN_HALF_WIDTH,
    MIN_TEST_FUNCTIONS,
    SPARE_TEST_FUNCTIONS,
    WINDOW_HALF_WIDTH,
    half_width,
    bump_count,
)
from trms.identify.replay import make_replay

#: The nominal parameters a free 2-DOF log determines (the demo's refit list): 16 weak-form
#: regressors per axis, more than the 18 test functions of a 3.6 s fit segment at the narrowest
#: width (0.1 s) can carry with 3 residual degrees of freedom.
NOMINAL = ("G_c", "G_s", "f_vpsi", "f_cpsi", "C_c", "phi_0", "f_vphi", "f_cphi", "C_Tm_pos", "C_Tt_pos",
           "C_Rm_pos", "C_Rt", "I_psi", "I_phi", "k_tm", "k_tt")


@pytest.mark.parametrize("duration, width", [(60.0, WINDOW_HALF_WIDTH), (18.0, WINDOW_HALF_WIDTH),
                                             (5.4, 5.4 / (2 * MIN_TEST_FUNCTIONS)), (2.0, MIN_HALF_WIDTH)])
def test_half_width_adapts_to_the_fit_segment(duration: float, width: float) -> None:
    assert half_width(duration) == pytest.approx(width)
    if width > MIN_HALF_WIDTH:
        assert math.floor(duration / (2 * half_width(duration)) + 1e-9) >= MIN_TEST_FUNCTIONS


def test_count_follows_the_regression() -> None:
    assert bump_count(4, 0) == MIN_TEST_FUNCTIONS
    assert bump_count(16, 6) == 16 + 6 + SPARE_TEST_FUNCTIONS
    assert half_width(24.0, bump_count(16, 6)) == pytest.approx(24.0 / (2 * 28))


def test_undetermined_weak_form_does_not_switch_discovery_off() -> None:
    """A 6 s log (3.6 s fit segment) with a pitch drag: with 16 nominal regressors every torque
    candidate's weak-form t is NaN, yet the drag gets its output-error fit and held-out scores
    (before, it was dropped unfitted with "t = nan"), and the discovery says why. The drag is
    strong (c_dpsi = 0.03): with 16 parameters fitted on 3.6 s a weaker one leaves a baseline
    that the estimation error allowed for calls consistent, and then no candidate is fitted."""
    spec = SynthSpec(duration=6.0, sample_rate=100.0, excitation="prbs", seed=3,
                     effects={"pitch_quadratic_drag": {"c_dpsi": 0.03}})
    synth = synthesize(spec)
    channels = {"u_m": synth.u[:, 0], "u_t": synth.u[:, 1], "psi": synth.measured["psi"], "phi": synth.measured["phi"]}
    lg = Log(synth.time, channels, "short.csv", [], ExperimentConfig())
    replay = make_replay(lg)
    found = discover(replay, nominal=NOMINAL, candidates=["pitch_quadratic_drag"], max_effects=1)
    drag = [c for c in found.candidates if c.name == "pitch_quadratic_drag"]
    assert drag and "prescreen" not in drag[0].reason
    assert math.isnan(drag[0].scores["weak_form_t"])
    assert any("weak form is undetermined" in n for n in found.notes)
    assert math.isfinite(drag[0].scores["holdout_improvement"])
