"""Tests of the synthetic log generator :mod:`trms.synth`.

Short logs (5-20 s at 100 Hz) keep the suite fast; the C core runs them in milliseconds, the
NumPy reference path (structure the core cannot express) in about 0.3 s.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from trms.cli import synth as synth_cli
from trms.data import synth
from trms.data.logs import find_sidecar, load_log
from trms.data.synth import LogFormat, Measurement, SynthError, SynthSpec
from trms.model import scenarios
from trms.model.description import default_parameters
from trms.runtime import core

Q4096 = 2.0 * math.pi / 4096


@pytest.fixture(autouse=True, scope="module")
def _core_built(built: object) -> None:
    """The C core library must be current (struct layout read from the headers)."""


def spec(**kw: object) -> SynthSpec:
    base: dict[str, object] = {"duration": 10.0, "sample_rate": 100.0, "excitation": "multisine", "seed": 7}
    return SynthSpec(**{**base, **kw})  # type: ignore[arg-type]


# ----------------------------------------------------------------------------------------------
# excitation
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["square_pitch", "square_yaw", "sines", "squares"])
def test_paper_excitations_are_the_scenarios(name: str) -> None:
    s = spec(excitation=name, duration=30.0, sample_rate=200.0)
    t, u = synth.excitation(s)
    ref = getattr(scenarios, name)(30.0, 1 / 200.0)
    assert t.shape == (6001,) and u.shape == (6001, 2)
    np.testing.assert_array_equal(t, ref.t)
    np.testing.assert_allclose(u, ref.u, rtol=0, atol=5e-7)  # rounded to the log's 1 uV


def test_square_levels() -> None:
    _, u = synth.excitation(spec(excitation="squares", duration=30.0))
    assert set(np.unique(u[:, 0])) == {0.8, 1.6} and set(np.unique(u[:, 1])) == {-0.6, 0.6}


def test_multisine_levels_and_seed() -> None:
    _, u = synth.excitation(spec(excitation="multisine", duration=60.0))
    assert abs(u[:, 0] - 1.2).max() == pytest.approx(0.5, abs=1e-6)
    assert abs(u[:, 1]).max() == pytest.approx(0.8, abs=1e-6)
    np.testing.assert_array_equal(u, np.round(u, 6))
    np.testing.assert_array_equal(u, synth.excitation(spec(excitation="multisine", duration=60.0))[1])
    assert not np.array_equal(u, synth.excitation(spec(excitation="multisine", duration=60.0, seed=8))[1])


def test_prbs_levels_clock_and_seed() -> None:
    s = spec(excitation="prbs", duration=60.0, prbs_clock=0.5, prbs_levels_m=(1.0, 1.5), prbs_levels_t=(-0.5, 0.7))
    t, u = synth.excitation(s)
    assert set(np.unique(u[:, 0])) == {1.0, 1.5} and set(np.unique(u[:, 1])) == {-0.5, 0.7}
    for column in u.T:
        switches = t[1:][np.diff(column) != 0]
        np.testing.assert_allclose(switches / 0.5, np.round(switches / 0.5), atol=1e-9)
        assert switches.size > 20  # 120 clocks of a balanced sequence
    assert not np.array_equal(u[:, 0] > 1.25, u[:, 1] > 0.1)
    np.testing.assert_array_equal(u, synth.excitation(s)[1])
    other = SynthSpec(**{**s.to_dict(), "seed": 8, "measurement": s.measurement})
    assert not np.array_equal(u, synth.excitation(other)[1])


@pytest.mark.parametrize("order", range(5, 13))
def test_prbs_is_maximum_length(order: int) -> None:
    n = 2**order - 1
    bits = synth.prbs_bits(n + order, order, 1)
    windows = {tuple(bits[k:k + order]) for k in range(n)}
    assert len(windows) == n  # every non-zero register state once per period
    np.testing.assert_array_equal(bits[n:], bits[:order])


def test_free_decay_is_rotors_off() -> None:
    _, u = synth.excitation(spec(excitation="free_decay"))
    assert not u.any()


def test_amplitude_drives_into_saturation_and_log_keeps_the_command() -> None:
    """u_m = 1.2 +- 1.6 exceeds u_max = 2.5: the log shows 2.8, the model acts on 2.5."""
    log = synth.synthesize(spec(excitation="square_pitch", duration=30.0, amplitude=4.0))
    assert log.u[:, 0].max() == pytest.approx(2.8) and log.u[:, 0].min() == pytest.approx(-0.4)
    clipped = core.simulate(log.time, np.clip(log.u, -2.5, 2.5), log.model_values)
    np.testing.assert_array_equal(log.clean["psi"], clipped["psi"])
    # driven this hard the beam would loop over the top (701 rad); the rig's pitch stops hold it
    assert np.max(np.abs(log.clean["psi"])) < log.model_values["psi_max"] + 0.05


# ----------------------------------------------------------------------------------------------
# measurement
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cpr", [2000, 4096])
def test_quantisation_is_exact(cpr: int) -> None:
    q = 2.0 * math.pi / cpr
    log = synth.synthesize(spec(measurement=Measurement(cpr=cpr, sigma_psi=0.0, sigma_phi=0.0)))
    for channel in ("psi", "phi"):
        counts = log.measured[channel] / q
        np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-9)
        assert np.abs(log.measured[channel] - log.clean[channel]).max() <= 0.5 * q * (1 + 1e-12)
        assert np.unique(counts.round()).size > 20


def test_noise_sigma_from_a_long_static_log() -> None:
    """Beam at rest in its equilibrium with the rotors off: the log is the noise alone.

    For N independent normal samples (N - 1) s^2 / sigma^2 is chi-square with N - 1 degrees of
    freedom, so s / sigma has a standard deviation of 1/sqrt(2(N - 1)) = 0.29 % for 60 s at
    1 kHz. The estimates must lie within four of those (a 6e-5 two-sided chance for an unlucky
    seed; the test is deterministic anyway). Noise streams are independent per channel.
    """
    p = default_parameters()
    psi_eq = math.atan(p["G_s"] / p["G_c"])
    sigmas = {"psi": 1e-3, "phi": 5e-4, "omega_m": 2.0, "omega_t": 0.5}
    m = Measurement(cpr=0, tacho=True, **{f"sigma_{k}": v for k, v in sigmas.items()})
    log = synth.synthesize(spec(excitation="free_decay", duration=60.0, sample_rate=1000.0, measurement=m,
                                start={"psi": psi_eq, "phi": p["phi_0"]}))
    n = log.time.size
    bound = 4.0 / math.sqrt(2.0 * (n - 1))
    for channel, sigma in sigmas.items():
        assert np.ptp(log.clean[channel]) < 1e-9
        assert np.std(log.measured[channel], ddof=1) / sigma == pytest.approx(1.0, abs=bound)
    r = np.corrcoef(log.measured["psi"], log.measured["phi"])[0, 1]
    assert abs(r) < 4.0 / math.sqrt(n)


# ----------------------------------------------------------------------------------------------
# effects and structure
# ----------------------------------------------------------------------------------------------

CHANGES = [
    ({"effects": {"pitch_quadratic_drag": {"c_dpsi": 1e-3}}}, "c_core"),
    ({"effects": {"input_saturation": {"u_sat_m": 1.3}}}, "c_core"),
    ({"effects": {"sensor_offset": {"psi_offset": 0.05}}}, "c_core"),
    ({"structure": {"pitch_spring": {"k": 0.02}}}, "c_core"),
    ({"structure": {"pitch_spring": {"k": 0.02, "psi_rest": 0.3}}}, "numpy_reference"),
    ({"structure": {"periodic_disturbance": {"A": 0.01, "f": 0.8}}}, "numpy_reference"),
    ({"structure": {"input_backlash": {"b_m": 0.1, "b_t": 0.1}}}, "c_core"),
    ({"structure": {"encoder_backlash": {"b_psi": 0.01, "b_phi": 0.01}}}, "c_core"),
]


@pytest.mark.parametrize(("extra", "simulator"), CHANGES,
                         ids=[f"{next(iter(e.values()))!s:.40}" for e, _ in CHANGES])
def test_effect_changes_the_log(extra: dict[str, dict[str, dict[str, float]]], simulator: str) -> None:
    """Same seed, same noise: the difference is the effect, many encoder steps large."""
    clean = synth.synthesize(spec(duration=5.0))
    changed = synth.synthesize(spec(duration=5.0, **extra))
    assert changed.simulator == simulator
    assert np.abs(changed.measured["psi"] - clean.measured["psi"]).max() > 5 * Q4096
    np.testing.assert_array_equal(changed.u, clean.u)


def test_pitch_spring_is_the_generic_term_at_zero_rest_angle() -> None:
    log = synth.synthesize(spec(structure={"pitch_spring": {"k": 0.02}},
                                effects={"generic_term": {"g_psi_phi": 0.005}}))
    rig = {**log.spec.profile.values(), **log.spec.profile.stops()}  # the rig, its end stops on
    assert log.model_values == {**rig, "g_psi_phi": 0.005, "g_psi_psi": -0.02}
    direct = core.simulate(log.time, log.u, {**rig, "g_psi_psi": -0.02, "g_psi_phi": 0.005})
    np.testing.assert_array_equal(log.clean["psi"], direct["psi"])


def test_reference_path_matches_the_core() -> None:
    """The NumPy path with a spring torque tau = -k psi equals the C core with g_psi_psi = -k."""
    t, u = synth.excitation(spec(duration=5.0))
    values = {"c_dpsi": 1e-3, "psi_offset": 0.01}
    via_torque = synth.simulate_reference(t, u, values, lambda _t, psi: -0.02 * psi)
    via_core = core.simulate(t, u, {**values, "g_psi_psi": -0.02})
    for channel in ("psi", "phi", "omega_m", "omega_t"):
        scale = max(1.0, float(np.abs(via_core[channel]).max()))
        np.testing.assert_allclose(via_torque[channel], via_core[channel], rtol=0, atol=1e-6 * scale)


def test_input_backlash_is_a_play_on_the_command() -> None:
    log = synth.synthesize(spec(structure={"input_backlash": {"b_m": 0.1, "b_t": 0.05}}))
    assert np.abs(log.u_drive - log.u).max() <= 0.1 + 1e-12
    np.testing.assert_array_equal(log.clean["psi"], core.simulate(log.time, log.u_drive, {})["psi"])
    np.testing.assert_allclose(synth.play(np.array([0.0, 0.3, 0.1, 0.25, -0.3]), 0.1),
                               [0.0, 0.2, 0.2, 0.2, -0.2])


def test_locked_yaw_logs_pitch_only() -> None:
    log = synth.synthesize(spec(excitation="square_pitch", locked="yaw"))
    assert set(log.measured) == {"psi"} and np.ptp(log.clean["phi"]) == 0.0


def test_implausible_value_is_simulated_with_a_warning(caplog: pytest.LogCaptureFixture) -> None:
    synth.synthesize(spec(duration=2.0, effects={"pitch_quadratic_drag": {"c_dpsi": 0.02}}))
    assert "c_dpsi = 0.02 outside the plausible range" in caplog.text


# ----------------------------------------------------------------------------------------------
# files
# ----------------------------------------------------------------------------------------------

ROUND_TRIPS: dict[str, tuple[dict[str, Any], LogFormat]] = {
    "si_csv": ({}, LogFormat()),
    "deg_rpm_csv": ({"measurement": Measurement(tacho=True)}, LogFormat(angle_unit="deg", speed_unit="rpm")),
    "rig_signs_offsets": ({"effects": {"sensor_offset": {"psi_offset": 0.05, "phi_offset": -0.1}},
                           "measurement": Measurement(tacho=True)},
                          LogFormat(rig_sign_convention=True, declare_offsets=True)),
    "units_in_sidecar": ({"measurement": Measurement(tacho=True)},
                         LogFormat(angle_unit="deg", speed_unit="rpm", units_in_sidecar=True)),
    "locked_yaw": ({"excitation": "square_pitch", "locked": "yaw"}, LogFormat(angle_unit="deg")),
    "mat": ({"measurement": Measurement(tacho=True)}, LogFormat(fmt="mat")),
    "mat_deg_rig": ({"measurement": Measurement(tacho=True)},
                    LogFormat(fmt="mat", angle_unit="deg", speed_unit="rpm", rig_sign_convention=True)),
}


@pytest.mark.parametrize("case", ROUND_TRIPS)
def test_written_log_round_trips_through_the_loader(case: str, tmp_path: Path) -> None:
    extra, out = ROUND_TRIPS[case]
    log = synth.synthesize(spec(**extra))
    written = synth.write_log(log, tmp_path / f"run.{out.fmt}", out)
    assert (written.sidecar is not None) == (find_sidecar(written.log) is not None)
    loaded = load_log(written.log)
    np.testing.assert_allclose(loaded.time, log.time, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(loaded.channels["u_m"], log.u[:, 0])
    np.testing.assert_array_equal(loaded.channels["u_t"], log.u[:, 1])
    assert set(loaded.channels) == {"u_m", "u_t", *log.measured}
    offsets = loaded.config.offsets
    for channel, values in log.measured.items():
        sign = -1.0 if out.rig_sign_convention and channel in ("phi", "omega_t") else 1.0
        expected = values - sign * offsets.get(channel, 0.0)
        np.testing.assert_allclose(loaded.channels[channel], expected, rtol=1e-9, atol=1e-9)
    for channel in ("psi", "phi"):
        if channel in log.measured:  # within quantisation and noise of the model's output
            bound = 0.5 * Q4096 + 6 * log.spec.measurement.sigma(channel)
            truth = log.clean[channel] - log.model_values.get(f"{channel}_offset", 0.0) * bool(offsets)
            assert np.abs(loaded.channels[channel] - truth).max() < bound


def test_csv_layout(tmp_path: Path) -> None:
    log = synth.synthesize(spec(measurement=Measurement(tacho=True)))
    path = synth.write_log(log, tmp_path / "run.csv", LogFormat(angle_unit="deg", speed_unit="rpm")).log
    lines = path.read_text().splitlines()
    assert lines[0] == "time,u_m,u_t,psi[deg],phi[deg],omega_m[rpm],omega_t[rpm]"
    assert len(lines) == log.time.size + 1 and "-0," not in path.read_text()


def test_truth_file(tmp_path: Path) -> None:
    s = spec(effects={"stribeck_friction": {"f_spsi": 1e-3}}, structure={"periodic_disturbance": {"A": 0.01}})
    log = synth.synthesize(s)
    written = synth.write_log(log, tmp_path / "run.csv")
    assert written.truth.name == "run.truth.json" and written.sidecar is None
    truth = json.loads(written.truth.read_text())
    assert truth["log"] == "run.csv" and truth["simulator"] == "numpy_reference"
    assert truth["effects"] == {"stribeck_friction": {"f_spsi": 1e-3, "v_spsi": 0.05, "f_sphi": 0.0, "v_sphi": 0.05}}
    assert truth["structure"]["periodic_disturbance"]["parameters"] == {"A": 0.01, "f": 0.5, "phase": 0.0}
    assert truth["active_effects"] == ["stribeck_friction"]
    assert truth["seed"] == 7 and truth["noise"] == {"psi": 2e-4, "phi": 2e-4}
    assert truth["quantum_rad"]["psi"] == pytest.approx(Q4096)
    assert truth["log_sha256"] == hashlib.sha256(written.log.read_bytes()).hexdigest()
    assert SynthSpec.from_dict(truth["spec"]) == s
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.truth.json"]  # no temp files left


def test_deterministic_with_a_seed(tmp_path: Path) -> None:
    s = spec(excitation="prbs")
    a, b = synth.synthesize(s), synth.synthesize(s)
    for channel in a.measured:
        np.testing.assert_array_equal(a.measured[channel], b.measured[channel])
    first = synth.write_log(a, tmp_path / "a.csv").log.read_bytes()
    assert synth.write_log(b, tmp_path / "b.csv").log.read_bytes() == first
    other = synth.synthesize(SynthSpec(**{**s.to_dict(), "seed": 8, "measurement": s.measurement}))
    assert not np.array_equal(other.measured["psi"], a.measured["psi"])


# ----------------------------------------------------------------------------------------------
# bad specs
# ----------------------------------------------------------------------------------------------

BAD: dict[str, tuple[dict[str, Any], str]] = {
    "unknown effect": ({"effects": {"pitch_drag": {"c_dpsi": 1e-3}}}, "did you mean 'pitch_quadratic_drag'"),
    "unknown parameter": ({"effects": {"pitch_quadratic_drag": {"c_psi": 1e-3}}}, "its parameters: c_dpsi"),
    "no values": ({"effects": {"pitch_quadratic_drag": {}}}, "needs parameter values"),
    "stays off": ({"effects": {"stribeck_friction": {"v_spsi": 0.1}}}, "stays off"),
    "not a number": ({"effects": {"pitch_quadratic_drag": {"c_dpsi": "big"}}}, "finite number"),
    "structure as effect": ({"effects": {"pitch_spring": {"k": 0.01}}}, "pass it under structure"),
    "effect as structure": ({"structure": {"sensor_offset": {"psi_offset": 0.1}}}, "pass it under effects"),
    "unknown structure": ({"structure": {"hysteresis": {"b": 0.1}}}, "known structure"),
    "rate too low": ({"sample_rate": 50.0}, "outside 100..1000 Hz"),
    "rate too high": ({"sample_rate": 2000.0}, "outside 100..1000 Hz"),
    "too short": ({"duration": 1.0}, "use duration >= 1.99 s"),
    "excitation": ({"excitation": "chirp"}, "choose one of"),
    "prbs level": ({"prbs_levels_m": (0.5, 3.0)}, "amplitude > 1"),
    "prbs clock": ({"prbs_clock": 0.015}, "multiple of 0.01 s"),
    "amplitude": ({"amplitude": 0.0}, "amplitude must be in"),
    "locked": ({"locked": "roll"}, "locked must be one of"),
    "locked both": ({"locked": "both"}, "tacho=True"),
    "locked reference": ({"locked": "yaw", "structure": {"periodic_disturbance": {"A": 0.01}}}, "free both axes"),
    "start": ({"start": {"theta": 0.1}}, "states: psi"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_spec_raises_synth_error(case: str) -> None:
    kw, message = BAD[case]
    with pytest.raises(SynthError, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        spec(**kw)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(("kw", "message"), [({"cpr": 10}, "2000 or 4096"), ({"sigma_psi": -1.0}, ">= 0")])
def test_bad_measurement(kw: dict[str, float], message: str) -> None:
    with pytest.raises(SynthError, match=message):
        Measurement(**kw)  # type: ignore[arg-type]


def test_bad_output_and_spec_keys() -> None:
    with pytest.raises(SynthError, match="angle_unit must be one of rad, deg"):
        LogFormat(angle_unit="grad")
    with pytest.raises(SynthError, match="did you mean 'sample_rate'"):
        SynthSpec.from_dict({"sample_rat": 100.0})


# ----------------------------------------------------------------------------------------------
# demo log and command line
# ----------------------------------------------------------------------------------------------


def test_bundled_demo_log_regenerates_identically(tmp_path: Path) -> None:
    bundled = synth.default_log_path()
    assert bundled.is_file(), "bundled demo log missing: run python -m trms synth --demo python/trms/data"
    written = synth.write_demo_log(tmp_path)
    assert written.log.read_bytes() == bundled.read_bytes(), "regenerate with python -m trms synth --demo python/trms/data"
    assert written.truth.read_bytes() == synth.truth_path(bundled).read_bytes()
    assert bundled.stat().st_size < 1_000_000
    log = load_log(bundled)
    assert len(log) == 6001 and log.dt == pytest.approx(0.01) and set(log.channels) == {"u_m", "u_t", "psi", "phi"}
    truth = json.loads(synth.truth_path(bundled).read_text())
    assert truth["effects"] == {"pitch_quadratic_drag": {"c_dpsi": 1e-3}} and truth["sidecar"] is None


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.csv"
    argv = [str(out), "--duration", "5", "--excitation", "prbs", "--prbs-clock", "0.5", "--deg", "--rig-signs",
            "--effect", "pitch_quadratic_drag:c_dpsi=1e-3", "--structure", "input_backlash:b_m=0.05,b_t=0.05",
            "--cpr", "2000", "--tacho", "--rpm"]
    assert synth_cli.main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    truth = json.loads(synth.truth_path(out).read_text())
    assert truth["spec"]["measurement"]["cpr"] == 2000 and truth["output"]["rig_sign_convention"]
    assert set(load_log(out).channels) == {"u_m", "u_t", "psi", "phi", "omega_m", "omega_t"}
    again = tmp_path / "again.csv"
    assert synth_cli.main([str(again), "--spec", str(synth.truth_path(out)), "--deg", "--rig-signs", "--rpm"]) == 0
    assert again.read_bytes() == out.read_bytes()


def test_cli_errors_and_listing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert synth_cli.main([str(tmp_path / "x.csv"), "--rate", "50"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("trms synth: error: sample_rate 50 Hz") and err.count("\n") == 1
    assert synth_cli.main([str(tmp_path / "x.csv"), "--effect", "pitch_quadratic_drag:c_dpsi"]) == 2
    assert "expected PARAM=VALUE" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
    assert synth_cli.main(["--list"]) == 0
    listing = capsys.readouterr().out
    assert "pitch_quadratic_drag: c_dpsi" in listing and "periodic_disturbance" in listing


def _commands(path: Path, t: np.ndarray) -> np.ndarray:
    u = np.column_stack([0.9 + 0.3 * np.sin(0.7 * t), np.where(np.sin(0.4 * t) >= 0, 0.5, -0.5)])
    path.write_text("time,u_m,u_t\n" + "".join(f"{a:.3f},{b:.6f},{c:.6f}\n" for a, (b, c) in zip(t, u)))
    return u


def test_input_file_is_played_as_given(tmp_path: Path) -> None:
    """``synth --input`` holds the file's commands on the file's grid: the log's commands are the
    file's to its 6 decimals, its length and rate are the file's, and the truth names the file."""
    t = np.arange(0.0, 12.0, 0.01)
    u = _commands(tmp_path / "next_run.csv", t)
    out = tmp_path / "log2.csv"
    assert synth_cli.main([str(out), "--input", str(tmp_path / "next_run.csv"), "--seed", "3",
                           "--effect", "pitch_quadratic_drag:c_dpsi=2e-3"]) == 0
    lg = load_log(out)
    assert len(lg) == t.size and lg.dt == pytest.approx(0.01)
    np.testing.assert_array_equal(np.column_stack([lg.channels["u_m"], lg.channels["u_t"]]), np.round(u, 6))
    truth = json.loads(synth.truth_path(out).read_text())
    assert truth["spec"]["excitation"] == "input" and truth["spec"]["input"].endswith("next_run.csv")


@pytest.mark.parametrize("extra, words", [(["--duration", "5"], "drop --duration"),
                                          (["--excitation", "prbs"], "drop --excitation")])
def test_input_file_refuses_a_grid_of_its_own(tmp_path: Path, capsys, extra: list[str], words: str) -> None:
    _commands(tmp_path / "in.csv", np.arange(0.0, 5.0, 0.01))
    assert synth_cli.main([str(tmp_path / "x.csv"), "--input", str(tmp_path / "in.csv"), *extra]) == 2
    assert words in capsys.readouterr().err and not (tmp_path / "x.csv").exists()


def test_uneven_input_file_and_a_lone_input_excitation_are_refused(tmp_path: Path) -> None:
    t = np.concatenate([np.arange(0.0, 3.0, 0.01), np.arange(3.0, 6.0, 0.02)])
    _commands(tmp_path / "uneven.csv", t)
    with pytest.raises(SynthError, match="irregular sampling"):
        synth.synthesize(SynthSpec(excitation="input", input=str(tmp_path / "uneven.csv"),
                                   **synth.input_grid(tmp_path / "uneven.csv")))
    with pytest.raises(SynthError, match="go together"):
        SynthSpec(excitation="input")


def test_an_input_run_starts_at_rest_as_a_rig_run_does(tmp_path: Path) -> None:
    """A commands file is played from rest, the beam hanging still, where the design predicted it:
    the pitch starts where gravity balances at zero command (the paper's rig: about -0.51 rad,
    G_s / G_c with the cable at rest), and ``start`` still overrides it."""
    t = np.arange(0.0, 3.0, 0.01)
    _commands(tmp_path / "in.csv", t)
    spec = SynthSpec(excitation="input", input=str(tmp_path / "in.csv"), **synth.input_grid(tmp_path / "in.csv"))
    values = synth.model_values(spec)
    x = np.zeros(6)
    x[0], x[1] = values["psi_start"], values["phi_start"]
    assert -0.7 < values["psi_start"] < -0.3
    full = {**default_parameters(), **values}
    assert abs(core.rhs(x, np.zeros(2), full)[2]) < 1e-9 * abs(core.rhs(np.zeros(6), np.zeros(2), full)[2])
    override = dataclasses.replace(spec, start={"psi": 0.0})
    assert synth.model_values(override)["psi_start"] == 0.0
