"""The TRAS yaw family (trms.tools.tras_family): short 1 kHz tail-step logs diagnosed with the
TRAS profile, and sweeps that record a failed log instead of ending."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.tools import free_sweep, tras_family
from trms.tools.tras_family import CASES, TrasTask, run_task, tras_log


def test_logs_are_what_a_tras_records() -> None:
    """Pitch clamped, main rotor off, a PWM tail step, 1 kHz, the yaw beyond one turn."""
    log, truth = tras_log(TrasTask("clean", 0, 12.0))
    assert log.config.locked == "pitch" and log.config.multi_turn_yaw and log.config.is_pwm("u_t")
    assert round(1.0 / log.dt) == 1000 and np.all(log.channels["u_m"] == 0.0)
    assert np.ptp(log.channels["phi"]) > 2 * math.pi
    assert truth["C_c"] == 0.0 and truth["lock_psi"]


@pytest.mark.parametrize("seed", [1, 2])
def test_clean_short_log_is_no_significant_effect(seed: int) -> None:
    """Seed 2 leaves the yaw inertia unrefitted, 10 % off its truth, and the refit's compensation
    for it shows in the held-out segment at 8 x the noise. Only the allowance for the unrefitted
    parameters' prior spread (trms.identify.discovery.nominal.held_out_directions) calls that
    consistent; with the refitted parameters' estimation error alone it was `unexplained_residual`."""
    outcome = run_task(TrasTask("clean", seed, 5.0))
    assert outcome.verdict == "no_significant_effect" and outcome.outcome == "clean_ok"


def test_a_failing_log_is_counted_not_fatal(monkeypatch) -> None:
    def broken(*_args: object, **_kw: object) -> object:
        raise np.linalg.LinAlgError("Eigenvalues did not converge")

    monkeypatch.setattr("trms.pipeline.diagnose.analyse", broken)
    outcome = run_task(TrasTask("per_turn", 0, 5.0))
    assert (outcome.verdict, outcome.outcome) == ("error", "error")
    table = free_sweep.outcome_table([outcome])
    assert table.splitlines()[0].endswith("| failed |") and table.splitlines()[-1].endswith("| 1 |")


def test_cases_expect_what_the_catalog_can_name() -> None:
    assert CASES["per_turn"].expected is None  # the generic term's, outside the catalog
    assert all(CASES[n].expected == (n,) for n in CASES if n not in ("clean", "per_turn"))
    assert tras_family.summary_lines([]).count("-") >= 3


def test_a_free_turning_yaw_offers_only_periodic_yaw_torques() -> None:
    """No cable on a multi-turn yaw: a torque of phi must repeat every turn, so the cable's
    stiffening and the generic phi terms are not offered; sin(phi) and cos(phi) are."""
    from trms.identify.discovery.candidates import build_candidate, generic_library, log_setting
    from trms.identify.replay import make_replay

    log, _ = tras_log(TrasTask("clean", 0, 5.0))
    replay = make_replay(log, {"C_c": 0.0, "lock_psi": True})
    setting = log_setting(replay)
    assert not setting.cable
    library = generic_library(setting, ())
    assert "g_phi_sinphi" in library and "g_phi_cosphi" in library
    assert "g_phi_phi" not in library and "g_psi_phi" not in library
    assert not build_candidate("cable_cubic_stiffness", setting, replay.base).params


def test_the_several_step_experiment_is_one_rig_stepped_to_each_level() -> None:
    """Its logs share the truth and differ in the step level and in their noise; its first log is
    the single 8 s log of the same seed (the same level and noise)."""
    logs = [tras_log(TrasTask("clean", 0, tras_family.STEPS_DURATION, level)) for level in range(tras_family.STEPS)]
    levels = {float(lg.channels["u_t"][-1]) for lg, _ in logs}
    assert levels == set(tras_family.LEVELS)
    assert all(truth == logs[0][1] for _, truth in logs)
    single, _ = tras_log(TrasTask("clean", 0, tras_family.STEPS_DURATION))
    assert np.array_equal(single.channels["phi"], logs[0][0].channels["phi"])
    assert TrasTask("clean", 0, 8.0, steps=True).name == "clean:3x8s"


def test_a_failing_experiment_is_counted_not_fatal(monkeypatch) -> None:
    def broken(*_args: object, **_kw: object) -> object:
        raise np.linalg.LinAlgError("Eigenvalues did not converge")

    monkeypatch.setattr("trms.pipeline.diagnose.analyse", broken)
    outcome = run_task(TrasTask("clean", 0, 8.0, steps=True))
    assert (outcome.case, outcome.verdict, outcome.outcome) == ("clean:3x8s", "error", "error")
