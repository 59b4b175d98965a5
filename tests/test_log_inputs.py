"""Logs brought from another rig: range checks after offsets, multi-turn yaw, PWM from the header,
files merged on time, commands described as steps, and the command-line flags that say the same
as a sidecar (:mod:`trms.data.logs`, ``trms diagnose``).

Every refusal is one line; through the command line it is exit status 2 with nothing written.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from hostile_paths import tree_digest
from trms.cli.main import _experiment_config as experiment_config
from trms.cli.main import main, parser
from trms.data.logs import (
    ExperimentConfig,
    LogConfigError,
    LogDataError,
    LogError,
    LogFileError,
    LogFormatError,
    StepInput,
    load_log,
    load_sidecar,
)
from trms.identify.replay import make_replay
from trms.identify.tras.experiments import is_pwm
from trms.model.description import default_parameters
from trms.pipeline.diagnose import nominal_pool

N = 1000  # samples of the test logs: 10 s at 100 Hz
DT = 0.01


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    """Columns with full precision; the header is the dict keys as given."""
    np.savetxt(path, np.column_stack(list(columns.values())), fmt="%.17g", delimiter=",",
               header=",".join(columns), comments="")
    return path


def time_base(n: int = N, dt: float = DT, start: float = 0.0) -> np.ndarray:
    return start + np.arange(n) * dt


def yaw_log(path: Path, yaw_deg: np.ndarray) -> Path:
    """A yaw-only log (pitch clamped, rotors off) with the yaw in degrees."""
    return write_csv(path, {"time": time_base(yaw_deg.size), "phi[deg]": yaw_deg})


YAW_ONLY = {"locked": "pitch", "rotors_off": True}


def one_line_error(path: Path, **kwargs: object) -> LogError:
    with pytest.raises(LogError) as info:
        load_log(path, **kwargs)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)
    return info.value


def cli_refuses(capsys: pytest.CaptureFixture[str], root: Path, *argv: str) -> str:
    """``trms diagnose ...``: exit 2, one line on stderr, nothing written under ``root``."""
    before = tree_digest(root)
    assert main(["diagnose", *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("trms diagnose: error: "), err
    assert tree_digest(root) == before
    return err


# ----------------------------------------------------------------------------------------------
# range checks on the model's values, multi-turn yaw
# ----------------------------------------------------------------------------------------------


def test_offset_brings_a_yaw_into_one_turn(tmp_path: Path) -> None:
    """580.1 deg is beyond one turn; the declared offset of one turn leaves 220.1 deg (3.84 rad)."""
    yaw = np.linspace(0.0, 580.1, N)
    path = yaw_log(tmp_path / "kat.csv", yaw)
    err = one_line_error(path, config=ExperimentConfig(**YAW_ONLY))
    assert isinstance(err, LogDataError) and "reaches 580.1 deg" in str(err) and "beyond one turn" in str(err)
    assert '--multi-turn-yaw / sidecar "multi_turn_yaw": true' in str(err)
    log = load_log(path, ExperimentConfig(**YAW_ONLY, offsets={"phi": 2 * math.pi}))
    np.testing.assert_allclose(log.channels["phi"], np.radians(yaw) - 2 * math.pi, rtol=0, atol=1e-12)


def test_multi_turn_yaw_accepts_several_turns(tmp_path: Path) -> None:
    yaw = np.linspace(0.0, 641.0, N)  # the TRAS yaw turned up to 641 deg
    log = load_log(yaw_log(tmp_path / "kat.csv", yaw), ExperimentConfig(**YAW_ONLY, multi_turn_yaw=True))
    np.testing.assert_allclose(log.channels["phi"], np.radians(yaw), rtol=1e-15)
    pitch = write_csv(tmp_path / "pitch.csv", {"time": time_base(), "psi[deg]": np.linspace(0, 400, N)})
    err = one_line_error(pitch, config=ExperimentConfig(locked="yaw", rotors_off=True, multi_turn_yaw=True))
    assert "beyond one turn" in str(err)  # the pitch always has its stops


def test_radian_range_is_checked_after_the_offset(tmp_path: Path) -> None:
    """A radian column at 7 rad 'looks like degrees'; with a 1 rad zero offset it reads 6 rad."""
    psi = np.linspace(0.0, 7.0, N)
    path = write_csv(tmp_path / "p.csv", {"time": time_base(), "psi": psi})
    assert "looks like degrees: use psi[deg], --unit psi=deg" in str(
        one_line_error(path, config=ExperimentConfig(locked="yaw", rotors_off=True)))
    log = load_log(path, ExperimentConfig(locked="yaw", rotors_off=True, offsets={"psi": 1.0}))
    assert float(np.max(log.channels["psi"])) == pytest.approx(6.0, abs=1e-12)
    err = one_line_error(path, config=ExperimentConfig(locked="yaw", rotors_off=True, offsets={"psi": -1.0}))
    assert "(8 rad after the offset -1 rad)" in str(err)


# ----------------------------------------------------------------------------------------------
# PWM from the header or the sidecar
# ----------------------------------------------------------------------------------------------


def rotor_log(path: Path, header: str) -> Path:
    t = time_base()
    return write_csv(path, {"time": t, header: np.where(t < 5, 0.0, 0.4), "omega_t": np.zeros(N)})


@pytest.mark.parametrize("header, units, pwm", [
    ("u_t[pwm]", {}, True),
    ("u_t[duty]", {}, True),
    ("u_t", {"u_t": "pwm"}, True),
    ("u_t", {}, False),
    ("u_t[V]", {}, False),
    ("u_t[pwm]", {"u_t": "V"}, False),  # the config overrides the header, with a note
])
def test_pwm_is_recognised_wherever_it_is_declared(tmp_path: Path, header: str, units: dict[str, str],
                                                   pwm: bool) -> None:
    cfg = ExperimentConfig(locked="both", defaults={"u_m": 0.0}, units=units)
    log = load_log(rotor_log(tmp_path / "r.csv", header), cfg)
    assert log.config.is_pwm("u_t") is pwm and is_pwm(log, "u_t") is pwm
    assert not is_pwm(log, "u_m")
    np.testing.assert_array_equal(log.channels["u_t"], np.where(log.time < 5, 0.0, 0.4))


@pytest.mark.parametrize("header, refit", [("u_t[pwm]", True), ("u_t", False)])
def test_a_pwm_header_offers_the_drive_gain_for_refit(tmp_path: Path, header: str, refit: bool) -> None:
    """diagnose's nominal pool gains k_ut for a PWM tail command, declared in the header alone."""
    log = load_log(rotor_log(tmp_path / "r.csv", header), ExperimentConfig(locked="both", defaults={"u_m": 0.0}))
    assert ("k_ut" in nominal_pool(make_replay(log))) is refit


def test_declared_units_do_not_change_the_config_given(tmp_path: Path) -> None:
    cfg = ExperimentConfig(locked="both", defaults={"u_m": 0.0})
    log = load_log(rotor_log(tmp_path / "r.csv", "u_t[pwm]"), cfg)
    assert cfg.units == {} and log.config.units == {"u_t": "pwm"}
    assert load_log(tmp_path / "r.csv", log.config).channels.keys() == log.channels.keys()


# ----------------------------------------------------------------------------------------------
# files merged on time
# ----------------------------------------------------------------------------------------------


def angle_mat(path: Path, t: np.ndarray) -> Path:
    """Angles in degrees at 1 kHz, as a .mat matrix: time, pitch, yaw."""
    scipy.io.savemat(path, {"ang": np.column_stack([t, 10 * np.sin(t), 20 * np.cos(t)])})
    return path


def speed_csv(path: Path, t: np.ndarray) -> Path:
    """Rotor speeds in rpm, affine in time: linear interpolation reproduces them to rounding."""
    return write_csv(path, {"time[ms]": t * 1e3, "w_main[rpm]": 1000 + 50 * t, "w_tail[rpm]": -800 + 10 * t})


MERGE = {
    "locked": None, "defaults": {"u_m": 0.0, "u_t": 0.0},
    "files": [
        {"path": "angle.mat", "units": {"psi": "deg", "phi": "deg"},
         "column_map": {"time": "ang(:,1)", "psi": "ang(:,2)", "phi": "ang(:,3)"}},
        {"path": "speed.csv", "column_map": {"omega_m": "w_main", "omega_t": "w_tail"}},
    ],
}


def merge_folder(root: Path, angle_t: np.ndarray, speed_t: np.ndarray, sidecar: dict = MERGE) -> Path:
    data = root / "data"
    data.mkdir()
    angle_mat(data / "angle.mat", angle_t)
    speed_csv(data / "speed.csv", speed_t)
    (data / "run.json").write_text(json.dumps(sidecar))
    return data / "run.json"


def test_merge_on_the_first_files_time_base(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Angles at 1 kHz over 0..12 s, speeds at 100 Hz over 2..10 s: the merged log is the angle file's
    grid within 2..10 s; paths are taken relative to the sidecar, wherever the process runs."""
    angle_t, speed_t = np.arange(12_000) * 1e-3, 2.0 + np.arange(801) * 0.01
    side = merge_folder(tmp_path, angle_t, speed_t)
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    log = load_log(side)
    keep = (angle_t >= speed_t[0]) & (angle_t <= speed_t[-1])
    np.testing.assert_allclose(log.time, angle_t[keep], rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.channels["psi"], np.radians(10 * np.sin(log.time)), rtol=1e-12, atol=1e-15)
    rpm = math.pi / 30
    np.testing.assert_allclose(log.channels["omega_m"], (1000 + 50 * log.time) * rpm, rtol=1e-12)
    np.testing.assert_allclose(log.channels["omega_t"], (-800 + 10 * log.time) * rpm, rtol=1e-12)
    assert any("cut to their common time span 2 to 10 s" in n for n in log.notes)
    assert any("interpolated onto the time base of" in n for n in log.notes)
    assert log.config.files[1].path == os.path.join(side.parent, "speed.csv")
    again = load_log(side.parent / "angle.mat", sidecar=side)  # one of the files as the log
    np.testing.assert_array_equal(again.channels["omega_t"], log.channels["omega_t"])


def test_files_that_do_not_overlap_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    side = merge_folder(tmp_path, np.arange(5000) * 1e-3, 20.0 + np.arange(500) * 0.01)
    err = one_line_error(side)
    assert isinstance(err, LogDataError) and "files merged on time do not overlap" in str(err)
    assert "angle.mat spans 0 to 4.999 s" in str(err) and "speed.csv spans 20 to 24.99 s" in str(err)
    assert "do not overlap" in cli_refuses(capsys, tmp_path, str(side), "--out", str(tmp_path / "out"))


def test_diagnose_never_writes_over_a_merged_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The folder holding the merged files (not the sidecar given as the log) is an input too."""
    merge_folder(tmp_path, np.arange(5000) * 1e-3, np.arange(500) * 0.01)
    sidecar = json.loads(json.dumps(MERGE))
    for part in sidecar["files"]:
        part["path"] = f"data/{part['path']}"
    side = tmp_path / "run.json"
    side.write_text(json.dumps(sidecar))
    err = cli_refuses(capsys, tmp_path, str(side), "--out", str(tmp_path / "data"), "--force")
    assert "which trms never replaces" in err


@pytest.mark.parametrize("change, words", [
    (lambda s: s["files"][1]["column_map"].update(psi="w_main"), "psi is mapped in both 'angle.mat' and"),
    (lambda s: s.update(column_map={"psi": "x"}), '--map / sidecar "column_map": with "files"'),
    (lambda s: s["files"].append({"path": "x.csv", "colum_map": {}}), "unknown key 'colum_map'"),
    (lambda s: s["files"][0].update(units={"psi": "furlong"}), "unknown unit 'furlong' for psi"),
    (lambda s: s.update(files="angle.mat"), 'sidecar "files": must be a list'),
])
def test_bad_files_entries_are_refused(tmp_path: Path, change, words: str) -> None:
    sidecar = json.loads(json.dumps(MERGE))
    change(sidecar)
    side = tmp_path / "run.json"
    side.write_text(json.dumps(sidecar))
    with pytest.raises(LogConfigError) as info:
        load_sidecar(side)
    assert words in str(info.value)


def test_a_channel_found_in_two_files_is_refused(tmp_path: Path) -> None:
    side = merge_folder(tmp_path, np.arange(5000) * 1e-3, np.arange(500) * 0.01)
    t = np.arange(5000) * 1e-3
    scipy.io.savemat(side.parent / "angle.mat", {"ang": np.column_stack([t, np.zeros((5000, 2))]),
                                                 "omega_m": np.zeros(5000)})  # found by name
    err = one_line_error(side)
    assert isinstance(err, LogFormatError) and "omega_m is in two merged files" in str(err)
    assert "(omega_m)" in str(err) and "(column 2 'w_main[rpm]')" in str(err)


def test_each_merged_file_is_opened_safely(tmp_path: Path) -> None:
    side = merge_folder(tmp_path, np.arange(5000) * 1e-3, np.arange(500) * 0.01)
    speed = side.parent / "speed.csv"
    speed.unlink()
    os.mkfifo(speed)
    err = one_line_error(side)
    assert isinstance(err, LogFileError) and "is a FIFO (named pipe), not a regular file" in str(err)
    assert str(speed) in str(err)


def test_a_merge_must_provide_what_the_experiment_needs(tmp_path: Path) -> None:
    sidecar = json.loads(json.dumps(MERGE))
    sidecar["defaults"] = {"u_t": 0.0}
    side = merge_folder(tmp_path, np.arange(5000) * 1e-3, np.arange(500) * 0.01, sidecar)
    err = one_line_error(side)
    assert isinstance(err, LogFormatError) and "missing column 'u_m'" in str(err)
    assert "--default u_m=0" in str(err) and "angle.mat:" in str(err)


def test_a_json_log_without_files_and_a_stranger_are_refused(tmp_path: Path) -> None:
    side = merge_folder(tmp_path, np.arange(5000) * 1e-3, np.arange(500) * 0.01)
    empty = tmp_path / "empty.json"
    empty.write_text("{}")
    assert 'must name the log\'s files (sidecar "files")' in str(one_line_error(empty))
    other = write_csv(tmp_path / "other.csv", {"time": time_base(), "psi": np.zeros(N), "phi": np.zeros(N)})
    assert 'the log is not one of the files named in "files"' in str(one_line_error(other, sidecar=side))


# ----------------------------------------------------------------------------------------------
# commands described as steps
# ----------------------------------------------------------------------------------------------


def speed_only(path: Path) -> Path:
    """Tail rotor speed only, the rig's command not logged (10 s at 100 Hz)."""
    return write_csv(path, {"time": time_base(), "omega_t[rpm]": np.zeros(N)})


STEP = {"locked": "both", "defaults": {"u_m": 0.0}, "inputs": {"u_t": {"step": {"t": 5.0, "from": 0, "to": -0.2}}}}


def test_step_input_on_the_log_time_base(tmp_path: Path) -> None:
    log = load_log(speed_only(tmp_path / "s.csv"), STEP)
    u = log.channels["u_t"]
    first = int(np.argmax(log.time >= 5.0))
    assert np.all(u[:first] == 0.0) and np.all(u[first:] == -0.2)
    assert log.time[first - 1] < 5.0 <= log.time[first]
    assert log.config.inputs == {"u_t": StepInput(t=5.0, before=0.0, after=-0.2)}
    assert ExperimentConfig.from_dict(json.loads(json.dumps(log.config.to_dict()))) == log.config


@pytest.mark.parametrize("step, units, words", [
    ({"t": 5.0, "from": 0, "to": 3.0}, {}, f"step value 3 is outside u_max (+-{default_parameters()['u_max']:g})"),
    ({"t": 5.0, "from": 0, "to": -1.5}, {"u_t": "pwm"}, "step value -1.5 is outside the PWM duty range (+-1)"),
    ({"t": 5.0, "from": 0}, {}, "a step needs exactly the keys t, from, to (got t, from)"),
    ({"t": "5", "from": 0, "to": 1}, {}, "step.t must be a finite number"),
])
def test_bad_step_descriptions_are_refused(step: dict, units: dict, words: str) -> None:
    with pytest.raises(LogConfigError) as info:
        ExperimentConfig(locked="both", defaults={"u_m": 0.0}, units=units, inputs={"u_t": {"step": step}})
    assert '--input / sidecar "inputs"[\'u_t\']' in str(info.value) and words in str(info.value)


def test_step_inputs_that_contradict_the_log_are_refused(tmp_path: Path) -> None:
    path = speed_only(tmp_path / "s.csv")
    late = json.loads(json.dumps(STEP))
    late["inputs"]["u_t"]["step"]["t"] = 12.0
    assert "step time 12 s is outside the log (0 to 9.99 s)" in str(one_line_error(path, config=late))
    logged = rotor_log(tmp_path / "r.csv", "u_t")
    assert "u_t is in the log already" in str(one_line_error(logged, config=STEP))
    with pytest.raises(LogConfigError, match="rotors_off.*is true but --input"):
        ExperimentConfig(locked="both", rotors_off=True, inputs=STEP["inputs"])
    with pytest.raises(LogConfigError, match="also has a constant in --default"):
        ExperimentConfig(locked="both", defaults={"u_t": 0.0}, inputs=STEP["inputs"])


# ----------------------------------------------------------------------------------------------
# command-line flags, the same as the sidecar
# ----------------------------------------------------------------------------------------------


def config_of(log: Path, *options: str) -> ExperimentConfig:
    return experiment_config(parser().parse_args(["diagnose", str(log), "--out", "o", *options]))


def test_flags_say_what_the_sidecar_says(tmp_path: Path) -> None:
    log = speed_only(tmp_path / "s.csv")
    flags = config_of(log, "--locked", "both", "--default", "u_m=0", "--input", "u_t=step:t=5,from=0,to=-0.2",
                      "--multi-turn-yaw", "--unit", "u_t=pwm", "--offset", "omega_t=1.5", "--map", "omega_t=omega_t")
    sidecar = ExperimentConfig.from_dict({**STEP, "multi_turn_yaw": True, "units": {"u_t": "pwm"},
                                          "offsets": {"omega_t": 1.5}, "column_map": {"omega_t": "omega_t"}})
    assert flags == sidecar
    assert config_of(log, "--default", "psi=-0.3", "--locked", "pitch").defaults == {"psi": -0.3}


@pytest.mark.parametrize("options, words", [
    (["--default", "x=1"], '--default / sidecar "defaults": unknown channel \'x\''),
    (["--default", "u_m=abc"], "--default 'u_m=abc': 'abc' is not a number"),
    (["--default", "u_m"], "--default 'u_m': must look like CHANNEL=VALUE"),
    (["--default", "u_m=0", "--default", "u_m=1"], "u_m is given twice"),
    (["--offset", "psi=nan"], '--offset / sidecar "offsets"[\'psi\'] must be a finite number'),
    (["--unit", "psi=furlong"], '--unit / sidecar "units": unknown unit \'furlong\''),
    (["--map", "theta=x"], '--map / sidecar "column_map": unknown channel \'theta\''),
    (["--sample-time", "0"], '--sample-time / sidecar "sample_time": must be > 0 s'),
    (["--input", "u_t=ramp:t=1"], "only steps are described, as CHANNEL=step:t=T,from=A,to=B"),
    (["--input", "u_t=step:t=1,from=0,to=9"], "step value 9 is outside u_max"),
    (["--input", "psi=step:t=1,from=0,to=1"], '--input / sidecar "inputs": unknown channel \'psi\''),
    (["--rotors-off", "--input", "u_t=step:t=1,from=0,to=1"], '--rotors-off / sidecar "rotors_off" is true'),
])
def test_every_flag_value_is_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str], options: list[str],
                                     words: str) -> None:
    log = speed_only(tmp_path / "s.csv")
    err = cli_refuses(capsys, tmp_path, str(log), "--out", str(tmp_path / "out"), *options)
    assert words in err, err


def test_missing_command_names_the_default_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = write_csv(tmp_path / "y.csv", {"time": time_base(), "phi": np.zeros(N), "u_t": np.zeros(N)})
    err = cli_refuses(capsys, tmp_path, str(log), "--out", str(tmp_path / "out"), "--locked", "pitch")
    assert "missing column 'u_m'" in err and "--default u_m=0" in err
    assert load_log(log, config_of(log, "--locked", "pitch", "--default", "u_m=0")).channels["u_m"].tolist() == [0.0] * N
