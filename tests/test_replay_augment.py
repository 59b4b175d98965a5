"""Replay of a log through the core, the augmented FMU writer and the atomic report folder."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from trms.data import synth
from trms.data.logs import load_log
from trms.identify import replay
from trms.runtime import fmu
from trms.runtime.augment import AugmentError, model_description_with, write_augmented_fmu


@pytest.fixture(scope="module")
def demo_log():
    return load_log(synth.default_log_path())


def test_replay_with_true_parameters_leaves_only_measurement_noise(built, demo_log) -> None:
    truth = synth.SynthSpec.from_dict(__import__("json").loads(
        synth.truth_path(synth.default_log_path()).read_text())["spec"])
    r = replay.make_replay(demo_log, synth.model_values(truth))
    res = r.residual()
    # encoder quantum 2*pi/4096 (uniform, variance q^2/12) plus white noise sigma: the residual of
    # the true model is that measurement error plus the initial-rate estimate's transient
    q = 2 * np.pi / truth.measurement.cpr
    floor = np.sqrt(q**2 / 12 + truth.measurement.sigma_psi**2)
    assert replay.rms(res[:, 0]) < 1.5 * floor
    assert r.channels == ("psi", "phi")


def test_split_is_contiguous_and_refuses_short_logs() -> None:
    s = replay.split_log(1000, 0.6)
    assert (s.fit.start, s.fit.stop, s.holdout.start, s.holdout.stop) == (0, 600, 600, 1000)
    with pytest.raises(replay.ReplayError, match="too short"):
        replay.split_log(100, 0.6)


def test_locked_axis_is_not_compared(built, demo_log) -> None:
    from dataclasses import replace

    locked = replace(demo_log, config=replace(demo_log.config, locked="yaw"))
    r = replay.make_replay(locked)
    assert r.channels == ("psi",) and r.base["lock_phi"] is True


def test_augmented_fmu_carries_start_values_and_reproduces_core(built, demo_log, tmp_path: Path) -> None:
    r = replay.make_replay(demo_log)
    values = r.values({"c_dpsi": 1.0e-3, "f_vpsi": 0.0031})
    path = write_augmented_fmu(values, demo_log.source, tmp_path / "aug.fmu")
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        xml = zf.read("modelDescription.xml").decode()
    assert 'start="0.001"' in xml and "fitted: trms diagnose" in xml
    run = fmu.simulate(r.t - r.t[0], r.u, {}, fmu=path, outputs=r.channels)
    np.testing.assert_array_equal(np.column_stack([run[c] for c in r.channels]), r.simulate({"c_dpsi": 1.0e-3, "f_vpsi": 0.0031}))


def test_augment_rejects_unknown_and_non_finite_values() -> None:
    with pytest.raises(AugmentError, match="not a parameter"):
        model_description_with({"no_such": 1.0}, "x")
    with pytest.raises(AugmentError, match="not finite"):
        model_description_with({"f_vpsi": float("nan")}, "x")
