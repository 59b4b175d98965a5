"""Tests of the measured-log loader :mod:`trms.data.logs`.

Malformed inputs are generated in ``tmp_path`` so that each case documents exactly which byte is
wrong; the real Inteco TRAS logs are read from the copy bundled in ``python/trms/data/tras``.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from trms.data import BUNDLED, TRAS_LOGS, logs
from trms.data.logs import (
    ExperimentConfig,
    LogConfigError,
    LogDataError,
    LogError,
    LogFileError,
    LogFormatError,
    display_path,
    load_log,
    load_sidecar,
    load_static_thrust,
    resolve_config,
    tras_presets,
)

TRAS_DIR = TRAS_LOGS  # the package's copy of ../shared/data/tras
ALL = ("time", "u_m", "u_t", "psi", "phi", "omega_m", "omega_t", "psi_dot", "phi_dot")


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def clean_signals(n: int = 300, dt: float = 0.01) -> dict[str, np.ndarray]:
    """Smooth, plausible signals in SI units for every channel."""
    t = np.arange(n) * dt
    return {
        "time": t,
        "u_m": 0.5 + 0.2 * np.sin(t),
        "u_t": -0.3 * np.cos(0.7 * t),
        "psi": 0.4 * np.sin(1.3 * t) - 0.2,
        "phi": 1.1 * np.sin(0.4 * t),
        "omega_m": 150.0 + 20.0 * np.sin(t),
        "omega_t": -80.0 + 5.0 * np.cos(t),
        "psi_dot": 0.52 * np.cos(1.3 * t),
        "phi_dot": 0.44 * np.cos(0.4 * t),
    }


def write_csv(path: Path, columns: dict[str, np.ndarray], delimiter: str = ",") -> Path:
    """Write columns with full precision (the header is the dict keys, as given)."""
    data = np.column_stack(list(columns.values()))
    np.savetxt(path, data, fmt="%.17g", delimiter=delimiter,
               header=delimiter.join(columns), comments="")
    return path


def csv_lines(n: int = 300) -> list[str]:
    """Lines (without newline) of a clean minimal CSV: index i is file line i + 1."""
    sig = clean_signals(n)
    names = ("time", "u_m", "u_t", "psi", "phi")
    rows = [",".join(f"{sig[k][i]:.10g}" for k in names) for i in range(n)]
    return [",".join(names), *rows]


def write_lines(path: Path, lines: list[str], ending: str = "\n") -> Path:
    path.write_text(ending.join(lines) + ending, encoding="utf-8")
    return path


def error_of(path: Path, **kwargs) -> LogError:
    with pytest.raises(LogError) as info:
        load_log(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message, "LogError messages must be one line"
    assert str(path) in message or "sidecar" in message or "config" in message.lower()
    return info.value


def pitch_only_config(**kwargs) -> ExperimentConfig:
    return ExperimentConfig(locked="yaw", rotors_off=True, **kwargs)


# ----------------------------------------------------------------------------------------------
# clean CSV and unit conversion
# ----------------------------------------------------------------------------------------------


def test_clean_si_csv_round_trip(tmp_path: Path) -> None:
    sig = clean_signals()
    log = load_log(write_csv(tmp_path / "run.csv", sig))
    np.testing.assert_array_equal(log.time, sig["time"])
    for name in ALL[1:]:
        np.testing.assert_array_equal(log.channels[name], sig[name], err_msg=name)
    assert log.dt == pytest.approx(0.01)
    assert len(log) == 300
    assert log.notes == []
    assert log.source == str(tmp_path / "run.csv")
    assert log.config == ExperimentConfig()


def test_unit_conversion_deg_rpm_ms(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {
        "time[ms]": sig["time"] * 1e3,
        "u_m": sig["u_m"],
        "u_t": sig["u_t"],
        "psi[deg]": np.degrees(sig["psi"]),
        "phi [deg]": np.degrees(sig["phi"]),
        "omega_m[rpm]": sig["omega_m"] * 30 / math.pi,
        "omega_t[rad/s]": sig["omega_t"],
        "psi_dot[deg/s]": np.degrees(sig["psi_dot"]),
        "phi_dot[°/s]": np.degrees(sig["phi_dot"]),
    }
    log = load_log(write_csv(tmp_path / "units.csv", cols))
    np.testing.assert_allclose(log.time, sig["time"], atol=1e-12)
    for name in ALL[1:]:
        np.testing.assert_allclose(log.channels[name], sig[name], rtol=1e-12, atol=1e-12,
                                   err_msg=name)
    text = " ".join(log.notes)
    assert "psi: converted deg -> rad" in text
    assert "omega_m: converted rpm -> rad/s" in text
    assert "time: converted ms -> s" in text


def test_column_order_free_extra_columns_ignored(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {"temperature[C]": np.full(300, 21.0), "phi": sig["phi"], "psi": sig["psi"],
            "u_t": sig["u_t"], "Time": sig["time"], "u_m": sig["u_m"]}
    log = load_log(write_csv(tmp_path / "order.csv", cols))
    np.testing.assert_array_equal(log.channels["phi"], sig["phi"])
    assert list(log.channels) == ["u_m", "u_t", "psi", "phi"]
    assert any("ignored extra columns: temperature[C]" in n for n in log.notes)


def test_unicode_header_with_bom_and_degree_sign(tmp_path: Path) -> None:
    sig = clean_signals()
    path = tmp_path / "unicode.csv"
    body = "\n".join(
        f"{sig['time'][i]:.17g},{sig['u_m'][i]:.17g},{sig['u_t'][i]:.17g},"
        f"{math.degrees(sig['psi'][i]):.17g},{math.degrees(sig['phi'][i]):.17g}"
        for i in range(300)
    )
    path.write_text("\ufefftime,u_m,u_t,psi[°],phi[ deg ]\n" + body + "\n", encoding="utf-8")
    log = load_log(path)
    np.testing.assert_allclose(log.channels["psi"], sig["psi"], rtol=1e-12)


def test_windows_1252_header_is_decoded_with_note(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = "time,u_m,u_t,psi[°],phi"
    path = tmp_path / "cp1252.csv"
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("cp1252"))
    log = load_log(path)
    assert any("Windows-1252" in n for n in log.notes)
    assert any("psi: converted deg -> rad" in n for n in log.notes)


def test_unknown_unicode_header_reports_missing_column(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = "time,u_m,u_t,ψ,phi"
    err = error_of(write_lines(tmp_path / "greek.csv", lines))
    assert "missing column 'psi'" in str(err)
    assert "'ψ'" in str(err)


@pytest.mark.parametrize("delimiter,name", [(";", "semicolon"), ("\t", "tab")])
def test_semicolon_and_tab_delimiters_accepted_with_note(
    tmp_path: Path, delimiter: str, name: str
) -> None:
    sig = clean_signals()
    log = load_log(write_csv(tmp_path / f"{name}.csv", sig, delimiter=delimiter))
    np.testing.assert_array_equal(log.channels["psi"], sig["psi"])
    assert any("delimiter" in n and repr(delimiter) in n for n in log.notes)


def test_comment_lines_before_header_and_crlf(tmp_path: Path) -> None:
    lines = ["# recorded on the rig", "# dt = 10 ms", *csv_lines()]
    log = load_log(write_lines(tmp_path / "comments.csv", lines, ending="\r\n"))
    assert len(log) == 300


def test_quoted_cells(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = '"time","u_m","u_t","psi[deg]","phi"'
    lines[5] = ",".join(f'"{c}"' for c in lines[5].split(","))
    log = load_log(write_lines(tmp_path / "quoted.csv", lines))
    assert len(log) == 300


def test_trailing_blank_lines_allowed(tmp_path: Path) -> None:
    path = write_lines(tmp_path / "trail.csv", [*csv_lines(), "", "  "])
    assert len(load_log(path)) == 300


# ----------------------------------------------------------------------------------------------
# experiment configuration
# ----------------------------------------------------------------------------------------------


def test_pitch_only_rotors_off_needs_only_time_and_psi(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "pitch.csv", {"time": sig["time"], "psi": sig["psi"]})
    log = load_log(path, pitch_only_config())
    assert set(log.channels) == {"psi", "u_m", "u_t"}
    assert not log.channels["u_m"].any() and not log.channels["u_t"].any()
    assert any("u_m: not in log" in n for n in log.notes)


def test_pitch_only_with_rotors_on_requires_inputs(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "pitch.csv", {"time": sig["time"], "psi": sig["psi"]})
    err = error_of(path, config=ExperimentConfig(locked="yaw"))
    assert isinstance(err, LogFormatError)
    assert "missing column 'u_m'" in str(err)
    assert "rotors_off" in str(err)


def test_yaw_only_requires_phi(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "yaw.csv", {"time": sig["time"], "psi": sig["psi"]})
    err = error_of(path, config=ExperimentConfig(locked="pitch", rotors_off=True))
    assert "missing column 'phi'" in str(err) and "locked='pitch'" in str(err)


def test_rotors_off_with_nonzero_input_is_noted(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {"time": sig["time"], "psi": sig["psi"], "u_m": sig["u_m"]}
    log = load_log(write_csv(tmp_path / "p.csv", cols), pitch_only_config())
    assert any("rotors_off but u_m is not zero" in n for n in log.notes)
    np.testing.assert_array_equal(log.channels["u_m"], sig["u_m"])


def test_rig_sign_convention_and_offsets(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "rig.csv", sig)
    cfg = ExperimentConfig(rig_sign_convention=True, offsets={"psi": 0.1, "phi": 0.2})
    log = load_log(path, cfg)
    for name in ("phi_dot", "omega_t", "u_t"):
        np.testing.assert_array_equal(log.channels[name], -sig[name])
    np.testing.assert_allclose(log.channels["phi"], -(sig["phi"] - 0.2))
    np.testing.assert_allclose(log.channels["psi"], sig["psi"] - 0.1)
    np.testing.assert_array_equal(log.channels["omega_m"], sig["omega_m"])


def test_column_map_and_units_override_for_csv(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {"t": sig["time"], "Pitch Position": np.degrees(sig["psi"]), "yaw[rad]": sig["phi"],
            "u_m": sig["u_m"], "u_t": sig["u_t"]}
    cfg = ExperimentConfig(column_map={"time": "t", "psi": "Pitch Position", "phi": "yaw"},
                           units={"psi": "deg", "phi": "deg"})
    # phi's header says rad, the config says deg: the config wins, with a note.
    cols["yaw[rad]"] = np.degrees(sig["phi"])
    log = load_log(write_csv(tmp_path / "mapped.csv", cols), cfg)
    np.testing.assert_allclose(log.channels["psi"], sig["psi"], rtol=1e-12)
    np.testing.assert_allclose(log.channels["phi"], sig["phi"], rtol=1e-12)
    assert any("overrides 'rad'" in n for n in log.notes)


def test_column_map_to_missing_header(tmp_path: Path) -> None:
    path = write_lines(tmp_path / "x.csv", csv_lines())
    err = error_of(path, config=ExperimentConfig(column_map={"psi": "Pitch"}))
    assert '--map / sidecar "column_map" maps psi to \'Pitch\'' in str(err) and "not in the header" in str(err)


def test_custom_unit_registry(tmp_path: Path) -> None:
    logs.register_unit("counts2048", "angle", 2 * math.pi / 2048)
    sig = clean_signals()
    cols = {"time": sig["time"], "psi[counts2048]": np.round(sig["psi"] / (2 * math.pi / 2048))}
    log = load_log(write_csv(tmp_path / "counts.csv", cols), pitch_only_config())
    np.testing.assert_allclose(log.channels["psi"], sig["psi"], atol=2 * math.pi / 2048)
    assert "counts2048" in logs.known_units("angle")


# ----------------------------------------------------------------------------------------------
# bad CSV data: every case raises LogError naming problem and location
# ----------------------------------------------------------------------------------------------


def test_file_not_found(tmp_path: Path) -> None:
    err = error_of(tmp_path / "nope.csv")
    assert isinstance(err, LogFileError) and "file not found" in str(err)


def test_directory_instead_of_file(tmp_path: Path) -> None:
    err = error_of(tmp_path)
    assert "is a directory" in str(err)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.csv"
    path.write_bytes(b"")
    err = error_of(path)
    assert isinstance(err, LogFileError) and "empty file" in str(err)


def test_header_only(tmp_path: Path) -> None:
    err = error_of(write_lines(tmp_path / "h.csv", csv_lines()[:1]))
    assert "no data rows" in str(err)


def test_binary_garbage(tmp_path: Path) -> None:
    path = tmp_path / "garbage.csv"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    err = error_of(path)
    assert isinstance(err, LogFormatError) and "not a text CSV" in str(err)
    assert "offset" in str(err)


def test_utf16_file(tmp_path: Path) -> None:
    path = tmp_path / "utf16.csv"
    path.write_bytes(("\n".join(csv_lines()) + "\n").encode("utf-16"))
    assert "UTF-16" in str(error_of(path))


def test_no_delimiter(tmp_path: Path) -> None:
    lines = [line.replace(",", " ") for line in csv_lines()]
    err = error_of(write_lines(tmp_path / "spaces.csv", lines))
    assert "no delimiter in header line 1" in str(err)


def test_decimal_comma_with_semicolon(tmp_path: Path) -> None:
    lines = [line.replace(",", ";") for line in csv_lines()]
    lines[3] = lines[3].replace(".", ",")
    err = error_of(write_lines(tmp_path / "decimal.csv", lines))
    assert "decimal comma" in str(err) and "row 3 (line 4)" in str(err)


def test_missing_column(tmp_path: Path) -> None:
    lines = [line.rsplit(",", 1)[0] for line in csv_lines()]
    err = error_of(write_lines(tmp_path / "nophi.csv", lines))
    assert isinstance(err, LogFormatError)
    assert "missing column 'phi'" in str(err) and "yaw angle" in str(err)
    assert err.column == "phi"


def test_non_numeric_cell_names_row_and_column(tmp_path: Path) -> None:
    lines = csv_lines()
    cells = lines[7].split(",")
    cells[3] = "abc"
    lines[7] = ",".join(cells)
    err = error_of(write_lines(tmp_path / "text.csv", lines))
    assert "non-numeric value 'abc'" in str(err)
    assert "column 4 'psi'" in str(err) and "row 7 (line 8)" in str(err)
    assert err.row == 7


def test_empty_cell(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[12] = lines[12].rsplit(",", 1)[0] + ","
    err = error_of(write_lines(tmp_path / "hole.csv", lines))
    assert "empty cell" in str(err) and "column 5 'phi'" in str(err) and "line 13" in str(err)


@pytest.mark.parametrize("token,kind", [("nan", "NaN"), ("NaN", "NaN"), ("inf", "Inf"),
                                        ("-Infinity", "Inf")])
def test_nan_and_inf(tmp_path: Path, token: str, kind: str) -> None:
    lines = csv_lines()
    cells = lines[20].split(",")
    cells[4] = token
    lines[20] = ",".join(cells)
    err = error_of(write_lines(tmp_path / "nan.csv", lines))
    assert isinstance(err, LogDataError)
    assert f"{kind} in column 5 'phi' at row 20 (line 21)" in str(err)


def test_short_row(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[30] = ",".join(lines[30].split(",")[:3])
    err = error_of(write_lines(tmp_path / "short.csv", lines))
    assert "row 30 (line 31) has 3 field(s) but the header has 5" in str(err)


def test_truncated_last_row(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {k: sig[k] for k in ("psi", "phi", "time", "u_m", "u_t")}
    cols["extra"] = np.zeros(300)
    path = write_csv(tmp_path / "cut.csv", cols)
    text = path.read_text()
    path.write_text(text.rstrip("\n").rsplit(",", 1)[0])  # last row loses its (unused) last cell
    err = error_of(path)
    assert "truncated" in str(err) and "last line 301" in str(err)


def test_blank_line_inside_data(tmp_path: Path) -> None:
    lines = csv_lines()
    lines.insert(50, "")
    err = error_of(write_lines(tmp_path / "blank.csv", lines))
    assert "blank line 51" in str(err)


def test_duplicate_column(tmp_path: Path) -> None:
    lines = [line + "," + line.split(",")[3] for line in csv_lines()]
    lines[0] = "time,u_m,u_t,psi,phi,psi[deg]"
    err = error_of(write_lines(tmp_path / "dup.csv", lines))
    assert "duplicate column for psi" in str(err)


def test_malformed_header_bracket(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = "time,u_m,u_t,psi[deg,phi"
    err = error_of(write_lines(tmp_path / "bracket.csv", lines))
    assert "malformed header cell 'psi[deg'" in str(err)


def test_unknown_unit_in_brackets(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = "time,u_m,u_t,psi[furlong],phi"
    err = error_of(write_lines(tmp_path / "unit.csv", lines))
    assert isinstance(err, LogFormatError)
    assert "unknown unit 'furlong' for psi" in str(err) and "deg" in str(err)
    assert "column 4 'psi[furlong]'" in str(err)


def test_unit_of_wrong_quantity(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] = "time,u_m,u_t,psi[rpm],phi"
    err = error_of(write_lines(tmp_path / "unit.csv", lines))
    assert "'rpm' is a angular_rate unit but psi is an angle" in str(err)


def test_degrees_in_radian_column(tmp_path: Path) -> None:
    sig = clean_signals()
    sig["psi"] = np.degrees(sig["psi"]) - 30.0
    err = error_of(write_csv(tmp_path / "deg.csv", sig))
    assert isinstance(err, LogDataError)
    assert "looks like degrees: use psi[deg]" in str(err)
    assert "column 4 'psi'" in str(err) and "row" in str(err)


def test_degree_column_beyond_one_turn(tmp_path: Path) -> None:
    sig = clean_signals()
    cols = {"time": sig["time"], "psi[deg]": np.degrees(sig["psi"]) * 100}
    err = error_of(write_csv(tmp_path / "turns.csv", cols), config=pitch_only_config())
    assert "implausible" in str(err) and "beyond one turn" in str(err)


def test_duplicated_timestamp(tmp_path: Path) -> None:
    sig = clean_signals()
    sig["time"][100] = sig["time"][99]
    err = error_of(write_csv(tmp_path / "dup_t.csv", sig))
    assert "duplicated timestamp" in str(err) and "row 101 (line 102)" in str(err)


def test_time_not_increasing(tmp_path: Path) -> None:
    sig = clean_signals()
    sig["time"][150:] -= 1.0
    err = error_of(write_csv(tmp_path / "back.csv", sig))
    assert "time not strictly increasing at row 151 (line 152)" in str(err)


def test_time_gap_rejected_naming_largest_gap(tmp_path: Path) -> None:
    sig = clean_signals()
    sig["time"][200:] += 0.5
    err = error_of(write_csv(tmp_path / "gap.csv", sig))
    assert isinstance(err, LogDataError)
    assert "irregular sampling: largest gap 0.51 s before row 201 (line 202)" in str(err)


def test_small_jitter_resampled_with_note(tmp_path: Path) -> None:
    sig = clean_signals()
    rng = np.random.default_rng(1)
    jittered = sig["time"] + rng.uniform(-0.0003, 0.0003, 300) * (np.arange(300) % 299 != 0)
    cols = dict(sig, time=jittered)
    # the recorded values are the true signal at the jittered instants
    cols["psi"] = 0.4 * np.sin(1.3 * jittered) - 0.2
    log = load_log(write_csv(tmp_path / "jitter.csv", cols))
    np.testing.assert_allclose(np.diff(log.time), 0.01, rtol=1e-9)
    np.testing.assert_allclose(log.channels["psi"], sig["psi"], atol=2e-4)
    assert any("jitter" in n and "resampled" in n for n in log.notes)


def test_too_short(tmp_path: Path) -> None:
    err = error_of(write_lines(tmp_path / "short.csv", csv_lines(150)))
    assert isinstance(err, LogDataError)
    assert "log too short: 150 samples, need at least 200" in str(err)


def test_min_samples_configurable(tmp_path: Path) -> None:
    path = write_lines(tmp_path / "short.csv", csv_lines(150))
    assert len(load_log(path, min_samples=100)) == 150


def test_max_rows_limit(tmp_path: Path) -> None:
    err = error_of(write_lines(tmp_path / "many.csv", csv_lines(300)), max_rows=250)
    assert "too many rows: 300 data rows exceed max_rows=250" in str(err)


def test_config_and_sidecar_together_rejected(tmp_path: Path) -> None:
    path = write_lines(tmp_path / "x.csv", csv_lines())
    side = tmp_path / "s.json"
    side.write_text("{}")
    with pytest.raises(LogConfigError, match="either config or sidecar"):
        load_log(path, ExperimentConfig(), sidecar=side)


# ----------------------------------------------------------------------------------------------
# sidecar JSON and ExperimentConfig validation
# ----------------------------------------------------------------------------------------------


def test_sidecar_found_next_to_log(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "run.csv", {"time": sig["time"], "psi[deg]": sig["psi"]})
    (tmp_path / "run.csv.json").write_text(json.dumps({
        "_comment": "pitch free response",
        "locked": "yaw", "rotors_off": True, "units": {"psi": "rad"},
        "offsets": {"psi": -0.2},
    }))
    log = load_log(path)
    assert log.config.locked == "yaw"
    np.testing.assert_allclose(log.channels["psi"], sig["psi"] + 0.2)
    assert any("config from sidecar" in n for n in log.notes)


def test_sidecar_with_stem_name_and_explicit_path(tmp_path: Path) -> None:
    sig = clean_signals()
    path = write_csv(tmp_path / "run2.csv", {"time": sig["time"], "phi": sig["phi"]})
    (tmp_path / "run2.json").write_text('{"locked": "pitch", "rotors_off": true}')
    assert load_log(path).config.locked == "pitch"
    other = tmp_path / "other.json"
    other.write_text('{"locked": "pitch", "rotors_off": true, "rig_sign_convention": true}')
    log = load_log(path, sidecar=other)
    np.testing.assert_array_equal(log.channels["phi"], -sig["phi"])


def test_sidecar_unknown_key_rejected(tmp_path: Path) -> None:
    side = tmp_path / "bad.json"
    side.write_text('{"lockd": "yaw"}')
    with pytest.raises(LogConfigError) as info:
        load_sidecar(side)
    assert "unknown key 'lockd'" in str(info.value) and str(side) in str(info.value)
    assert "locked" in str(info.value)


@pytest.mark.parametrize(
    "content,words",
    [
        ('{"locked": "roll"}', '--locked / sidecar "locked": must be one of'),
        ('{"rotors_off": "yes"}', '--rotors-off / sidecar "rotors_off": must be true or false'),
        ('{"multi_turn_yaw": 1}', '--multi-turn-yaw / sidecar "multi_turn_yaw": must be true or false'),
        ('{"offsets": {"pitch": 0.1}}', '--offset / sidecar "offsets": unknown channel \'pitch\''),
        ('{"defaults": {"x": 0}}', '--default / sidecar "defaults": unknown channel \'x\''),
        ('{"units": {"psi": "grad"}}', "unknown unit 'grad' for psi"),
        ('{"units": {"omega_m": "deg"}}', "'deg' is a angle unit but omega_m"),
        ('{"sample_time": -1}', '--sample-time / sidecar "sample_time": must be > 0'),
        ('{"offsets": {"psi": "0.1"}}', "must be a finite number"),
        ('{"column_map": {"psi": ""}}', '--map / sidecar "column_map"[\'psi\'] must be a non-empty string'),
        ('[1, 2]', "expected a JSON object"),
        ('{"locked": "yaw",}', "invalid JSON at line 1"),
    ],
)
def test_sidecar_validation(tmp_path: Path, content: str, words: str) -> None:
    side = tmp_path / "side.json"
    side.write_text(content)
    with pytest.raises(LogConfigError) as info:
        load_sidecar(side)
    assert words in str(info.value)
    assert str(side) in str(info.value)


def test_missing_sidecar() -> None:
    with pytest.raises(LogFileError, match="sidecar file not found"):
        load_sidecar("/nonexistent/side.json")


def test_resolve_config_precedence(tmp_path: Path) -> None:
    """config alone, else the sidecar given, else run.csv.json, else run.json, else defaults."""
    log = tmp_path / "run.csv"
    (tmp_path / "run.csv.json").write_text('{"locked": "yaw"}')
    (tmp_path / "run.json").write_text('{"locked": "pitch"}')
    other = tmp_path / "other.json"
    other.write_text('{"locked": "both"}')
    notes: list[str] = []
    assert resolve_config(log, notes=notes).locked == "yaw"
    assert notes == [f"config from sidecar {tmp_path / 'run.csv.json'}"]
    assert resolve_config(log, other).locked == "both"
    assert resolve_config(log, config={"rotors_off": True}, notes=notes).locked is None
    cfg = ExperimentConfig(locked="yaw")
    assert resolve_config(log, config=cfg) is cfg
    assert len(notes) == 1  # a config given reads no sidecar
    with pytest.raises(LogConfigError, match="either config or sidecar"):
        resolve_config(log, other, config=cfg)
    (tmp_path / "run.csv.json").unlink()
    assert resolve_config(log).locked == "pitch"
    (tmp_path / "run.json").unlink()
    assert resolve_config(log) == ExperimentConfig()


def test_resolve_config_overlay_updates_the_sidecar(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    (tmp_path / "run.csv.json").write_text(json.dumps({
        "locked": "yaw", "units": {"psi": "deg", "phi": "deg"}, "offsets": {"psi": 0.1}}))
    cfg = resolve_config(log, overlay={"locked": "pitch", "units": {"psi": "rad"}, "offsets": {"phi": 0.2}})
    assert cfg.locked == "pitch"
    assert cfg.units == {"psi": "rad", "phi": "deg"} and cfg.offsets == {"psi": 0.1, "phi": 0.2}
    assert resolve_config(log, overlay={}) == resolve_config(log)
    with pytest.raises(LogConfigError) as info:
        resolve_config(log, overlay={"units": {"psi": "furlong"}})
    assert str(info.value).startswith('config: --unit / sidecar "units": unknown unit \'furlong\' for psi')


def test_command_line_options_are_laid_over_the_sidecar(tmp_path: Path) -> None:
    cli = importlib.import_module("trms.cli.main")
    log = tmp_path / "run.csv"
    (tmp_path / "run.json").write_text('{"locked": "yaw", "units": {"psi": "deg"}}')

    def config(*options: str) -> ExperimentConfig:
        return cli._experiment_config(cli.parser().parse_args(["diagnose", str(log), "--out", "o", *options]))

    assert config() == load_sidecar(tmp_path / "run.json")
    cfg = config("--unit", "phi=deg", "--offset", "psi=0.1", "--rotors-off", "--locked", "pitch")
    assert cfg == ExperimentConfig(locked="pitch", rotors_off=True, units={"psi": "deg", "phi": "deg"},
                                   offsets={"psi": 0.1})
    (tmp_path / "other.json").write_text('{"rig_sign_convention": true}')
    assert config("--config", str(tmp_path / "other.json")) == ExperimentConfig(rig_sign_convention=True)
    (tmp_path / "run.json").unlink()
    assert config() == ExperimentConfig()


def test_config_dict_round_trip() -> None:
    cfg = tras_presets()["main_rotor_step.mat"]
    again = ExperimentConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert again == cfg
    assert ExperimentConfig.from_dict({}) == ExperimentConfig()


def test_config_direct_construction_is_validated() -> None:
    with pytest.raises(LogConfigError, match="unknown channel 'theta'"):
        ExperimentConfig(offsets={"theta": 1.0})


# ----------------------------------------------------------------------------------------------
# MATLAB .mat files (synthetic)
# ----------------------------------------------------------------------------------------------


def structure_with_time(n: int = 400, dt: float = 0.001) -> dict:
    """A Simulink 'Structure With Time' like the TRAS logs: signals(1) yaw, signals(2) pitch."""
    t = np.arange(n)[:, None] * dt
    signals = np.empty((1, 2), dtype=[("values", "O"), ("dimensions", "O"), ("label", "O")])
    signals[0, 0] = (10 * np.sin(t), np.array([[1]]), "Azimuth Angle")
    signals[0, 1] = (-20 * np.cos(t), np.array([[1]]), "Pitch Position")
    return {"SD1": {"time": t, "signals": signals, "blockName": "model/Angles"}}


SWT_CONFIG = {"locked": "yaw", "rotors_off": True,
              "column_map": {"psi": "SD1.signals(2).values", "phi": "SD1.signals(1).values"},
              "units": {"psi": "deg", "phi": "deg"}}


def test_mat_structure_with_time(tmp_path: Path) -> None:
    path = tmp_path / "swt.mat"
    scipy.io.savemat(path, structure_with_time())
    log = load_log(path, ExperimentConfig.from_dict(SWT_CONFIG))
    t = np.arange(400) * 0.001
    np.testing.assert_allclose(log.time, t, atol=1e-15)
    np.testing.assert_allclose(log.channels["psi"], np.radians(-20 * np.cos(t)))
    np.testing.assert_allclose(log.channels["phi"], np.radians(10 * np.sin(t)))
    assert "time <- SD1.time" in log.notes


def test_mat_zero_based_paths_are_equivalent(tmp_path: Path) -> None:
    path = tmp_path / "swt.mat"
    scipy.io.savemat(path, structure_with_time())
    a = load_log(path, ExperimentConfig.from_dict(SWT_CONFIG))
    cfg = dict(SWT_CONFIG, column_map={"psi": "SD1.signals[1].values",
                                       "phi": "SD1.signals[0].values", "time": "SD1.time"})
    b = load_log(path, ExperimentConfig.from_dict(cfg))
    np.testing.assert_array_equal(a.channels["psi"], b.channels["psi"])


def test_mat_sidecar(tmp_path: Path) -> None:
    path = tmp_path / "swt.mat"
    scipy.io.savemat(path, structure_with_time())
    (tmp_path / "swt.mat.json").write_text(json.dumps(SWT_CONFIG))
    assert load_log(path).config.locked == "yaw"


def test_mat_plain_matrix_with_sample_time(tmp_path: Path) -> None:
    path = tmp_path / "matrix.mat"
    data = np.column_stack([np.r_[np.zeros(100), np.full(300, 0.4)], np.linspace(0, 5, 400)])
    scipy.io.savemat(path, {"Pitch_char": data})
    cfg = ExperimentConfig(locked="both", sample_time=0.001, defaults={"u_t": 0.0},
                           column_map={"u_m": "Pitch_char[:,0]", "omega_m": "Pitch_char(:,2)"},
                           units={"omega_m": "rpm"})
    log = load_log(path, cfg)
    assert log.dt == pytest.approx(0.001)
    np.testing.assert_array_equal(log.channels["u_m"], data[:, 0])
    np.testing.assert_allclose(log.channels["omega_m"], data[:, 1] * math.pi / 30)


def test_mat_channels_named_variables_need_no_map(tmp_path: Path) -> None:
    sig = clean_signals()
    path = tmp_path / "named.mat"
    scipy.io.savemat(path, {k: sig[k][:, None] for k in ("time", "psi", "phi", "u_m", "u_t")})
    log = load_log(path)
    np.testing.assert_array_equal(log.channels["phi"], sig["phi"])


@pytest.mark.parametrize(
    "column_map,words",
    [
        ({"psi": "SD1.signals(3).values"}, "signal index 3 out of range for SD1.signals (1x2"),
        ({"psi": "SD1.signals[2].values"}, "signal index 3 out of range"),
        ({"psi": "SD1.signals(2).data"}, "struct SD1.signals(2) has no field 'data'"),
        ({"psi": "SD1.sigs(2).values"}, "struct SD1 has no field 'sigs'"),
        ({"psi": "SD1.signals.values"}, "1x2 struct array: index it"),
        ({"psi": "SD2.signals(2).values"}, "variable 'SD2'"),
        ({"psi": "SD1.signals(0).values"}, "MATLAB indices start at 1"),
        ({"psi": "SD1.signals{2}.values"}, "bad .mat path"),
        ({"psi": "SD1.signals(2).label"}, "is not numeric"),
    ],
)
def test_mat_path_errors(tmp_path: Path, column_map: dict, words: str) -> None:
    path = tmp_path / "swt.mat"
    scipy.io.savemat(path, structure_with_time())
    err = error_of(path, config=ExperimentConfig(locked="yaw", rotors_off=True,
                                                 column_map=column_map))
    assert words in str(err)


def test_mat_without_mapping_lists_contents(tmp_path: Path) -> None:
    path = tmp_path / "swt.mat"
    scipy.io.savemat(path, structure_with_time())
    err = error_of(path)
    assert "no channel mapping" in str(err)
    assert "SD1 (Structure With Time: signals(1) 'Azimuth Angle', signals(2) 'Pitch Position')" \
        in str(err)


def test_mat_matrix_needs_column(tmp_path: Path) -> None:
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"A": np.zeros((300, 2))})
    cfg = ExperimentConfig(locked="both", rotors_off=True, sample_time=0.01,
                           column_map={"omega_m": "A"})
    assert "is a 300x2 matrix: select one column" in str(error_of(path, config=cfg))


def test_mat_column_index_out_of_range(tmp_path: Path) -> None:
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"A": np.zeros((300, 2))})
    cfg = ExperimentConfig(locked="both", rotors_off=True, sample_time=0.01,
                           column_map={"omega_m": "A(:,3)"})
    assert "index 3 (1-based) out of range for axis 2 of A" in str(error_of(path, config=cfg))


def test_mat_length_mismatch(tmp_path: Path) -> None:
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"time": np.arange(300) * 0.01, "psi": np.zeros(299)})
    err = error_of(path, config=pitch_only_config())
    assert "psi (psi) has 299 samples but time has 300" in str(err)


def test_mat_without_time_or_sample_time(tmp_path: Path) -> None:
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"psi": np.zeros(300)})
    err = error_of(path, config=pitch_only_config())
    assert "missing column 'time'" in str(err) and "sample_time" in str(err)


def test_mat_nan_reports_row(tmp_path: Path) -> None:
    data = structure_with_time()
    data["SD1"]["signals"][0, 1][0][57, 0] = np.nan
    path = tmp_path / "nan.mat"
    scipy.io.savemat(path, data)
    err = error_of(path, config=ExperimentConfig.from_dict(SWT_CONFIG))
    assert "NaN in SD1.signals(2).values at row 58" in str(err)


def test_invalid_mat_file(tmp_path: Path) -> None:
    path = tmp_path / "fake.mat"
    path.write_text("time,psi\n0,1\n")
    err = error_of(path)
    assert isinstance(err, LogFormatError) and "not a valid MATLAB .mat file" in str(err)


def test_truncated_mat_file(tmp_path: Path) -> None:
    good = tmp_path / "good.mat"
    scipy.io.savemat(good, structure_with_time(4000))
    bad = tmp_path / "cut.mat"
    bad.write_bytes(good.read_bytes()[:5000])
    err = error_of(bad, config=ExperimentConfig.from_dict(SWT_CONFIG))
    assert "not a valid MATLAB .mat file" in str(err)


def test_mat_v73_hdf5_rejected(tmp_path: Path) -> None:
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5"
    blob = header.ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(512)
    path = tmp_path / "v73.mat"
    path.write_bytes(blob)
    err = error_of(path)
    assert "v7.3 (HDF5)" in str(err) and "-v7" in str(err)


# ----------------------------------------------------------------------------------------------
# shared TRAS measurements
# ----------------------------------------------------------------------------------------------

needs_tras = pytest.mark.skipif(
    not TRAS_DIR.is_dir(), reason=f"shared TRAS logs not found at {TRAS_DIR}"
)


@needs_tras
def test_tras_pitch_free_response() -> None:
    log = load_log(TRAS_DIR / "pitch_free_response.mat", tras_presets()["pitch_free_response.mat"])
    psi, phi, t = log.channels["psi"], log.channels["phi"], log.time
    assert log.dt == pytest.approx(0.001)
    assert log.duration == pytest.approx(62.265, abs=0.01)
    assert np.degrees(psi.min()) == pytest.approx(-57, abs=1.0)  # lifted before release
    final = psi[t > t[-1] - 5.0].mean()
    assert final == pytest.approx(math.radians(-29.7), abs=math.radians(0.3))
    assert np.degrees(np.ptp(phi)) < 3.0  # yaw is held: moves about 1.5 deg
    assert not log.channels["u_m"].any()  # rotors off
    # period of the damped oscillation after release, from upward zero crossings about "final"
    after = t > 6.5
    x = psi[after] - final
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = t[after][up]
    crossings = crossings[crossings < 30.0]  # while the amplitude is well above quantisation
    assert crossings.size >= 4
    assert np.median(np.diff(crossings)) == pytest.approx(2.85, abs=0.15)


@needs_tras
@pytest.mark.parametrize(
    "name,u,omega,n",
    [("main_rotor_step.mat", "u_m", "omega_m", 8022), ("tail_rotor_step.mat", "u_t", "omega_t",
                                                        6402)],
)
def test_tras_rotor_steps(name: str, u: str, omega: str, n: int) -> None:
    log = load_log(TRAS_DIR / name, tras_presets()[name])
    assert len(log) == n and log.dt == pytest.approx(0.001)
    other = "u_t" if u == "u_m" else "u_m"
    assert not log.channels[other].any()
    step = log.channels[u]
    assert step[0] == 0.0 and step[-1] == pytest.approx(0.4)
    assert np.flatnonzero(step > 0.2)[0] == pytest.approx(100, abs=2)
    w = log.channels[omega]
    assert abs(w[:50]).max() < 5.0  # at rest before the step (tacho offset only)
    rpm_final = w[-500:].mean() * 30 / math.pi
    assert 1000 < rpm_final < 2500
    assert any("tacho_tras" in note for note in log.notes)


@needs_tras
@pytest.mark.parametrize("rotor", ["ver", "hor"])
def test_tras_static_thrust(rotor: str) -> None:
    plus = load_static_thrust(TRAS_DIR / f"static_thrust_{rotor}_plus.mat")
    minus = load_static_thrust(TRAS_DIR / f"static_thrust_{rotor}_minus.mat")
    for st in (plus, minus):
        assert st.omega.shape == st.force.shape == (82,)
        assert np.isfinite(st.force).all()
    assert plus.omega.max() > 300 and plus.omega.min() > -5  # rad/s, one sense only
    assert minus.omega.min() < -300 and minus.omega.max() < 5


@needs_tras
def test_tras_files_without_config_explain_structure(tmp_path: Path) -> None:
    bare = tmp_path / "pitch_free_response.mat"  # without the sidecar bundled beside the original
    bare.write_bytes((TRAS_DIR / "pitch_free_response.mat").read_bytes())
    err = error_of(bare)
    assert "'Pitch Position'" in str(err) and "column_map" in str(err)


def test_static_thrust_missing_variable(tmp_path: Path) -> None:
    path = tmp_path / "thrust.mat"
    scipy.io.savemat(path, {"rpm": np.zeros((82, 2))})
    with pytest.raises(LogFormatError, match="variable 'force' missing"):
        load_static_thrust(path)


# ----------------------------------------------------------------------------------------------
# size
# ----------------------------------------------------------------------------------------------


def write_big_csv(path: Path, n: int) -> Path:
    """n rows of 5 columns, written in C speed (time in integer ms)."""
    suffix = ",0.25,-0.125,0.5,-1.5\n"
    with path.open("w") as fh:
        fh.write("time[ms],u_m,u_t,psi,phi\n")
        step = 1_000_000
        for start in range(0, n, step):
            fh.write(suffix.join(map(str, range(start, min(n, start + step)))) + suffix)
    return path


def _slow_enabled(config: pytest.Config) -> bool:
    expr = config.getoption("markexpr", "") or ""
    return ("slow" in expr and "not slow" not in expr) or os.environ.get("TRMS_RUN_SLOW") == "1"


def test_million_rows_load_quickly(tmp_path: Path) -> None:
    path = write_big_csv(tmp_path / "big.csv", 1_000_000)
    start = time.perf_counter()
    log = load_log(path)
    elapsed = time.perf_counter() - start
    assert len(log) == 1_000_000
    assert log.dt == pytest.approx(0.001)
    assert log.channels["phi"][-1] == -1.5
    assert elapsed < 10.0, f"1e6 rows took {elapsed:.1f} s"


@pytest.mark.slow
def test_ten_million_rows(tmp_path: Path, request: pytest.FixtureRequest) -> None:
    if not _slow_enabled(request.config):
        pytest.skip("slow: run with -m slow or TRMS_RUN_SLOW=1")
    path = write_big_csv(tmp_path / "huge.csv", 10_000_000)
    start = time.perf_counter()
    log = load_log(path)
    elapsed = time.perf_counter() - start
    assert len(log) == 10_000_000
    assert log.duration == pytest.approx(9999.999)
    assert elapsed < 120.0, f"1e7 rows took {elapsed:.1f} s"


# ----------------------------------------------------------------------------------------------
# messages show paths and quoted data safely (one line, no control characters)
# ----------------------------------------------------------------------------------------------


def test_display_path() -> None:
    assert display_path("/data/run 1/Messung_ψ.csv") == "/data/run 1/Messung_ψ.csv"
    assert display_path(Path("a\nb")) == "a\\nb"
    assert display_path(b"log\xff.csv") == "log\\xff.csv"
    assert display_path(os.fsdecode(b"log\xff.csv")) == "log\\xff.csv"
    assert display_path("a\\b\x00\x7f\x85\u2028\ufeff\U000e0001") == "a\\\\b\\x00\\x7f\\x85\\u2028\\ufeff\\U000e0001"
    assert display_path("*/ \"'<>&") == "*/ \"'<>&"


def test_log_error_message_has_no_control_characters() -> None:
    err = LogError("bad\x1b[2J cell\u2028second\nthird\x00", path="x\ny.csv")
    assert str(err) == "x\\ny.csv: bad\\x1b[2J cell second third\\x00"
    assert err.path == "x\ny.csv"


# ----------------------------------------------------------------------------------------------
# field counts: every data row has the header's number of fields
# ----------------------------------------------------------------------------------------------


def test_row_with_more_fields_than_header_is_refused(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[40] += ",7"
    err = error_of(write_lines(tmp_path / "wide.csv", lines))
    assert "row 40 (line 41) has 6 fields but the header has 5" in str(err) and err.row == 40


def test_short_row_missing_only_an_unused_cell_is_refused(tmp_path: Path) -> None:
    lines = [line + ",1" for line in csv_lines()]
    lines[0] += "extra"
    lines[0] = lines[0].replace(",1extra", ",extra")
    lines[60] = lines[60].rsplit(",", 1)[0]
    err = error_of(write_lines(tmp_path / "short.csv", lines))
    assert "row 60 (line 61) has 5 field(s) but the header has 6" in str(err)


def test_trailing_empty_header_cell_allows_rows_with_or_without_it(tmp_path: Path) -> None:
    lines = csv_lines()
    lines[0] += ","
    lines[1:150] = [line + "," for line in lines[1:150]]
    log = load_log(write_lines(tmp_path / "trailing.csv", lines))
    assert len(log) == 300


def test_quoted_delimiter_is_one_cell(tmp_path: Path) -> None:
    lines = csv_lines()
    cells = lines[9].split(",")
    cells[3] = '"0,5"'
    lines[9] = ",".join(cells)
    err = error_of(write_lines(tmp_path / "quoted.csv", lines))
    assert "non-numeric value '0,5' (decimal comma" in str(err) and "row 9 (line 10)" in str(err)


# ----------------------------------------------------------------------------------------------
# sample rate and span plausibility (after units): a time unit mix-up is named, with the fix
# ----------------------------------------------------------------------------------------------

DEMO_LOG = BUNDLED / "demo_log.csv"


def time_csv(path: Path, t: np.ndarray, name: str = "time") -> Path:
    sig = clean_signals(t.size)
    cols = {name: t, **{k: sig[k] for k in ("u_m", "u_t", "psi", "phi")}}
    return write_csv(path, cols)


@pytest.mark.parametrize(
    "t,unit,words",
    [
        (np.arange(1000) * 10.0, "ms", "milliseconds: use time[ms] in the header or --unit time=ms"),
        (np.arange(1000) * 1000.0, "us", "microseconds: use time[us] in the header or --unit time=us"),
        (np.arange(1000) * 1e-3 / 60, "min", "minutes: use time[min] in the header or --unit time=min"),
    ],
    ids=["ms_as_s", "us_as_s", "min_as_s"],
)
def test_time_in_other_unit_labelled_seconds(tmp_path: Path, t: np.ndarray, unit: str, words: str) -> None:
    err = error_of(time_csv(tmp_path / "t.csv", t))
    assert isinstance(err, LogDataError) and err.column == "column 1 'time'"
    assert "implausible for a rig log (20 Hz to 20 kHz)" in str(err)
    assert f"time looks like {words}" in str(err)
    cols = {f"time[{unit}]": t, **{k: clean_signals(t.size)[k] for k in ("u_m", "u_t", "psi", "phi")}}
    assert load_log(write_csv(tmp_path / "fixed.csv", cols)).dt == pytest.approx(0.01 if unit == "ms" else 0.001)


def test_unlabelled_millisecond_time_is_refused_at_once(tmp_path: Path) -> None:
    """60 000 samples with time 0..59 999: read as seconds a 1 Hz log over 16.7 h; the one unit that
    makes it plausible is ms (1 kHz over 60 s).  Refused before any fit could start."""
    path = time_csv(tmp_path / "t.csv", np.arange(60_000, dtype=float))
    start = time.perf_counter()
    err = error_of(path)
    assert time.perf_counter() - start < 5.0
    assert isinstance(err, LogDataError)
    assert "sample interval 1 s (1 Hz) is implausible for a rig log" in str(err)
    assert "time looks like milliseconds: use time[ms] in the header or --unit time=ms" in str(err)


def test_time_interval_message_names_interval_and_rate(tmp_path: Path) -> None:
    err = error_of(time_csv(tmp_path / "t.csv", np.arange(1000) * 10.0))
    assert "time column 1 'time': sample interval 10 s (0.1 Hz) is implausible" in str(err)


def test_seconds_labelled_milliseconds(tmp_path: Path) -> None:
    path = time_csv(tmp_path / "t.csv", np.arange(1000) * 0.01, name="time[ms]")
    err = error_of(path)
    assert "sample interval 1e-05 s (1e+05 Hz)" in str(err)
    assert "time looks like seconds: use time[s] in the header or --unit time=s" in str(err)


def test_mapped_time_column_hint_uses_its_header_name(tmp_path: Path) -> None:
    path = time_csv(tmp_path / "t.csv", np.arange(1000) * 10.0, name="t_stamp")
    err = error_of(path, config=ExperimentConfig(column_map={"time": "t_stamp"}))
    assert "use t_stamp[ms] in the header or --unit time=ms" in str(err)


def test_time_unit_from_config_hint_names_the_config(tmp_path: Path) -> None:
    path = time_csv(tmp_path / "t.csv", np.arange(1000) * 10.0, name="time[ms]")
    err = error_of(path, config=ExperimentConfig(units={"time": "s"}))
    assert 'set units {"time": "ms"} in the sidecar or --unit time=ms' in str(err)


def test_no_unit_makes_it_plausible(tmp_path: Path) -> None:
    err = error_of(time_csv(tmp_path / "t.csv", np.arange(1000) * 1e-12))
    assert "no time unit makes it plausible" in str(err)


@pytest.mark.parametrize("rate,ok", [(20.0, True), (19.9, False), (20_000.0, True), (20_100.0, False)])
def test_rate_band_edges(tmp_path: Path, rate: float, ok: bool) -> None:
    path = time_csv(tmp_path / "t.csv", np.arange(400) / rate)
    if ok:
        assert load_log(path).dt == pytest.approx(1 / rate)
    else:
        assert "implausible for a rig log" in str(error_of(path))


def test_mat_time_in_milliseconds(tmp_path: Path) -> None:
    data = structure_with_time()
    data["SD1"]["time"] = data["SD1"]["time"] * 1000.0  # 1 kHz logged in ms
    path = tmp_path / "ms.mat"
    scipy.io.savemat(path, data)
    err = error_of(path, config=ExperimentConfig.from_dict(SWT_CONFIG))
    assert "time SD1.time: sample interval 1 s (1 Hz)" in str(err)
    assert 'milliseconds: set units {"time": "ms"} in the sidecar or --unit time=ms' in str(err)
    fixed = dict(SWT_CONFIG, units={**SWT_CONFIG["units"], "time": "ms"})
    assert load_log(path, ExperimentConfig.from_dict(fixed)).dt == pytest.approx(0.001)


@pytest.mark.parametrize("value,words", [(10.0, "milliseconds: sample_time is in seconds, e.g. 0.01"),
                                         (1e-7, "sample interval 1e-07 s (1e+07 Hz)")])
def test_sample_time_option_is_checked(value: float, words: str) -> None:
    with pytest.raises(LogConfigError) as info:
        ExperimentConfig(locked="both", rotors_off=True, sample_time=value)
    assert '"sample_time": sample interval' in str(info.value) and words in str(info.value)


def test_span_over_a_day_is_refused(tmp_path: Path) -> None:
    """1.8e6 samples at 20 Hz (plausible rate) span 25 h."""
    path = tmp_path / "long.mat"
    scipy.io.savemat(path, {"w": np.zeros(1_800_000)})
    cfg = ExperimentConfig(locked="both", rotors_off=True, sample_time=0.05, column_map={"omega_m": "w"})
    err = error_of(path, config=cfg)
    assert isinstance(err, LogConfigError)
    assert "time built from sample_time: spans 9e+04 s (1.04 days): more than 1 day" in str(err)


def test_bundled_demo_log_passes_the_checks() -> None:
    log = load_log(DEMO_LOG)
    assert log.dt == pytest.approx(0.01) and len(log) == 6001


def test_minutes_are_a_time_unit() -> None:
    assert {"s", "ms", "us", "min"} <= set(logs.known_units("time"))

