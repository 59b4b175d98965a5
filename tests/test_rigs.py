"""Rig profiles and parameter files (trms.model.rigs): the precedence defaults < rig < --params,
the source of every value in the reports, bad parameter files refused in one line, and synth
writing only logs the rig could record."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trms.data import synth
from trms.model import rigs
from trms.model.description import default_parameters, parameters
from trms.pipeline.diagnose import run

DEFAULTS = default_parameters()


def _trms(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "trms", *args], cwd=cwd, capture_output=True, text=True, check=False)


# ---- profiles ----------------------------------------------------------------------------------

def test_every_profile_sets_known_parameters_with_a_source() -> None:
    declared = {v.name for v in parameters()}
    assert rigs.DEFAULT_RIG == "trms" and set(rigs.RIGS) == {"trms", "tras"}
    for profile in rigs.RIGS.values():
        assert set(profile.values()) <= declared and set(profile.stops()) <= declared
        assert all(n.source for n in profile.nominal.values())
        lo, hi = profile.pitch_range
        assert lo < math.atan2(-DEFAULTS["G_s"], -DEFAULTS["G_c"]) < hi  # the beam rests inside its range


def test_tras_is_the_calibrated_sibling_rig() -> None:
    tras = rigs.rig("tras")
    assert tras.multi_turn_yaw and tras.pwm_inputs and tras.sample_rate == 1000.0 and tras.yaw_range is None
    values = tras.values()
    assert values["C_c"] == 0.0 and values["u_max"] == 1.0  # no flat cable; PWM duty in [-1, 1]
    assert {"I_m1", "k_um", "I_t1", "k_ut", "f_vpsi", "f_cpsi", "G_c", "G_s"} <= set(values)
    assert "results.md" in tras.nominal["k_ut"].source
    assert tras.stops()["k_stop_phi"] == 0.0 < tras.stops()["k_stop_psi"]  # a multi-turn yaw has no stop
    assert not rigs.rig("trms").multi_turn_yaw and rigs.rig("trms").values().keys() == {
        "psi_min", "psi_max", "phi_min", "phi_max"}


def test_unknown_rig_is_refused_with_a_suggestion() -> None:
    with pytest.raises(rigs.RigError, match=r"unknown rig 'trass' \(did you mean 'tras'\?\); choose one of trms, tras"):
        rigs.rig("trass")


# ---- precedence and provenance -----------------------------------------------------------------

def test_precedence_defaults_then_rig_then_parameter_files() -> None:
    r = rigs.resolve("tras", [("a.json", {"C_c": 0.002, "f_vphi": 0.01}), ("python", {"f_vphi": 0.02})])
    assert r.values["R_m"] == DEFAULTS["R_m"] and r.sources["R_m"] == "default"
    assert r.values["k_ut"] == 10.6 and r.sources["k_ut"] == "rig:tras"
    assert r.values["C_c"] == 0.002 and r.sources["C_c"] == "params:a.json"  # the file over the rig
    assert r.values["f_vphi"] == 0.02 and r.sources["f_vphi"] == "params:python"
    assert set(r.overrides) == {n for n, s in r.sources.items() if s != "default"}
    prov = r.provenance()
    assert prov["rig"] == "tras" and prov["facts"]["multi_turn_yaw"] is True  # type: ignore[index]
    k_ut = prov["values"]["k_ut"]  # type: ignore[index]
    assert k_ut["source"] == "rig:tras" and "results.md" in k_ut["note"]
    assert len(prov["sources"]) == len(DEFAULTS)  # type: ignore[arg-type]


PITCH_LOW, PITCH_HIGH = rigs.ASSUMED_PITCH_RANGE


@pytest.mark.parametrize("extreme, on", [
    (PITCH_LOW + 0.1, False),                  # well inside: the baseline is the paper's model
    (PITCH_LOW + 0.5 * rigs.STOP_NEAR, True),  # comes to the stop
    (PITCH_LOW - 0.5 * rigs.STOP_NEAR, True),  # presses into it, as a hit does
    (PITCH_LOW - 2.0 * rigs.STOP_NEAR, False),  # beyond it: the profile's stop is not this rig's
])
def test_the_baseline_has_the_rigs_stops_where_the_log_reaches_them(extreme: float, on: bool) -> None:
    r, notes = rigs.resolve("trms").with_stops_reached({"psi": (extreme, 0.5), "phi": (-0.3, 0.3)})
    assert (r.values["k_stop_psi"] == rigs.STOP_STIFFNESS) is on and r.values["k_stop_phi"] == 0.0
    assert (r.sources["k_stop_psi"] == "rig:trms") is on and (r.sources["c_stop"] == "rig:trms") is on
    assert set(r.overrides) == {n for n, s in r.sources.items() if s != "default"}
    assert len(notes) == (extreme < PITCH_LOW + 0.1)  # a note whenever the log is at or past a stop
    if on:
        assert "end stops" in r.provenance()["values"]["k_stop_psi"]["note"]  # type: ignore[index]


def test_stops_a_file_set_or_a_rig_lacks_are_left_alone() -> None:
    near = {"psi": (PITCH_LOW, 0.5), "phi": (-3.0, 3.0)}
    chosen = rigs.resolve("trms", [("p.json", {"k_stop_psi": 0.0, "c_stop": 0.3})])
    r, _ = chosen.with_stops_reached(near)
    assert r.values["k_stop_psi"] == 0.0 and r.values["c_stop"] == 0.3
    r, notes = rigs.resolve("tras").with_stops_reached({"phi": (-12.0, 0.0)})  # a multi-turn yaw: no stop
    assert r.values["k_stop_phi"] == 0.0 and notes == []


def test_a_parameter_file_is_read_and_typed(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"C_c": 0, "max_steps": 5000.0, "lock_phi": True}))
    r = rigs.resolve_inputs("trms", f)
    assert r.values["C_c"] == 0.0 and r.values["max_steps"] == 5000 and isinstance(r.values["max_steps"], int)
    assert r.sources["lock_phi"] == f"params:{f}"


BAD = [
    ('{"C_cc": 0.1}', "unknown parameter 'C_cc' (did you mean 'C_c'?)"),
    ('{"C_c": NaN}', "C_c must be a finite number, got nan"),
    ('{"C_c": Infinity}', "C_c must be a finite number, got inf"),
    ('{"C_c": "0.016"}', "C_c must be a finite number, got '0.016'"),
    ('{"C_c": true}', "C_c must be a finite number, got True"),
    ('{"lock_psi": 1}', "lock_psi must be true or false, got 1"),
    ('{"max_steps": 2.5}', "max_steps must be a whole number"),
    ('{"C_c": -1}', "C_c = -1 outside its range"),
    ("[1, 2]", "must be a JSON object"),
    ("{", "not JSON"),
]


@pytest.mark.parametrize(("text", "words"), BAD, ids=[w[:24] for _, w in BAD])
def test_a_bad_parameter_file_is_refused_naming_it(tmp_path: Path, text: str, words: str) -> None:
    f = tmp_path / "bad.json"
    f.write_text(text)
    with pytest.raises(rigs.RigError) as info:
        rigs.read_parameters(f)
    assert str(info.value).startswith(f"params {f}: ") and words in str(info.value)


@pytest.mark.parametrize("command", ["synth", "diagnose"])
def test_a_bad_parameter_file_is_one_line_and_exit_2(tmp_path: Path, command: str) -> None:
    (tmp_path / "bad.json").write_text('{"C_c": NaN}')
    target = ["y.csv", "--duration", "5"] if command == "synth" else [str(synth.default_log_path()), "--out", "o"]
    proc = _trms(command, *target, "--params", "bad.json", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip() == f"trms {command}: error: params bad.json: C_c must be a finite number, got nan"
    assert not (tmp_path / "y.csv").exists() and not (tmp_path / "o").exists()


def test_diagnose_reports_the_source_of_every_value(built) -> None:
    """The Python API: the rig, a mapping over it; report.json's summary carries both."""
    log = synth.synthesize(synth.SynthSpec(duration=8.0, seed=3))
    lg = log.as_log("synthetic:rig-test")
    result = run(lg, None, rig="tras", parameters={"C_c": 0.016}, max_effects=0)
    rig = result.summary["rig"]
    assert rig["rig"] == "tras" and rig["sources"]["C_c"] == "params:python"  # type: ignore[index]
    assert rig["values"]["k_um"] == {"value": 27.3, "source": "rig:tras",  # type: ignore[index]
                                     "note": rigs.rig("tras").nominal["k_um"].source}
    assert result.parameters["C_c"] == 0.016 or "C_c" in result.summary["nominal"]["refitted"]  # type: ignore[index]


# ---- synth: logs the rig can record ------------------------------------------------------------

def test_an_aggressive_prbs_stays_within_the_pitch_range(built) -> None:
    """Without stops this run loops the beam over the top (2795 rad in 120 s); with the trms
    profile's stops the pitch stays within its range, but for the depth of a hit."""
    log = synth.synthesize(synth.SynthSpec(duration=120.0, excitation="prbs", seed=5))
    lo, hi = rigs.rig("trms").pitch_range
    assert lo - 0.03 < np.min(log.clean["psi"]) and np.max(log.clean["psi"]) < hi + 0.03
    assert np.max(log.clean["psi"]) > hi - 0.01 or np.min(log.clean["psi"]) < lo + 0.01  # it does hit a stop


def test_synth_spec_refuses_an_unknown_rig_and_bad_parameters() -> None:
    with pytest.raises(synth.SynthError, match="unknown rig 'trass' .*did you mean 'tras'"):
        synth.SynthSpec(rig="trass")
    with pytest.raises(synth.SynthError, match="params of the spec: unknown parameter 'k_stop'"):
        synth.SynthSpec(parameters={"k_stop": 1.0})
    assert synth.SynthSpec(rig="tras").sample_rate == 1000.0 and synth.SynthSpec().sample_rate == 100.0


def test_synth_refuses_a_log_beyond_the_range(built) -> None:
    spec = synth.SynthSpec(duration=120.0, excitation="prbs", seed=5, parameters={"k_stop_psi": 0.0})
    with pytest.raises(synth.SynthError, match="psi reaches .* beyond the trms rig's range .* cannot record"):
        synth.synthesize(spec)


def test_synth_tras_writes_a_tras_like_log(built, tmp_path: Path) -> None:
    proc = _trms("synth", "t.csv", "--rig", "tras", "--duration", "30", "--excitation", "prbs", "--seed", "5",
                 cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0] == "time,u_m[pwm],u_t[pwm],psi,phi" and len(lines) == 1 + 30001  # 1 kHz, 0 to 30 s
    data = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    assert np.max(np.abs(data[:, 1:3])) <= 1.0  # duties
    assert np.max(np.abs(data[:, 4])) > 2.0 * math.pi  # more than one turn of yaw
    truth = json.loads((tmp_path / "t.truth.json").read_text())
    assert truth["spec"]["rig"] == "tras" and truth["rig"]["multi_turn_yaw"] is True
    assert truth["model_values"]["C_c"] == 0.0 and truth["model_values"]["k_stop_phi"] == 0.0
    assert truth["active_effects"] == []  # the rig's own stops are no hidden effect


def test_synth_params_file_over_the_rig(built, tmp_path: Path) -> None:
    (tmp_path / "p.json").write_text('{"C_c": 0.004}')
    proc = _trms("synth", "t.csv", "--rig", "tras", "--rate", "200", "--duration", "5", "--params", "p.json",
                 cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    truth = json.loads((tmp_path / "t.truth.json").read_text())
    assert truth["spec"]["parameters"] == {"C_c": 0.004} and truth["model_values"]["C_c"] == 0.004
    assert truth["sample_time"] == pytest.approx(0.005)
