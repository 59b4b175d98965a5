"""`trms diagnose` end to end: the output contract, the augmented FMU reproducing the reported
numbers, and bad data refused with one line, exit status 2 and nothing written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trms.data import TRAS_LOGS, synth
from trms.data.logs import load_log
from trms.identify.replay import make_replay
from trms.pipeline.report import metrics
from trms.runtime import fmu

CONTRACT = {"verdict", "effects", "candidates", "baseline", "augmented", "split", "fmu"}


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "trms", *args], capture_output=True, text=True)


def test_report_contract(demo_report) -> None:
    out, report = demo_report
    assert CONTRACT <= set(report)
    for part in ("baseline", "augmented"):
        for segment in ("held_out", "whole"):
            for channel in ("psi", "phi"):
                assert set(report[part][segment][channel]) == {"rmse", "fit_percent", "noise_ratio"}
    assert {c["name"] for c in report["candidates"]} >= {"pitch_quadratic_drag", "input_delay", "generic_term"}
    for name in ("report.md", "report.html", "traces.png", "residuals.png", "autocorrelation.png",
                 "crosscorrelation.png", "effects.png", "trms_augmented.fmu"):
        assert (out / name).is_file()
    assert Path(report["fmu"]) == (out / "trms_augmented.fmu").resolve()


def test_demo_log_effect_is_found_and_halves_the_error(demo_report) -> None:
    _, report = demo_report
    truth = json.loads(synth.truth_path(synth.default_log_path()).read_text())
    hidden = set(truth["effects"])
    assert report["verdict"] == "effect_found"
    assert report["effects"][0]["name"] in hidden
    before = report["baseline"]["held_out"]["psi"]["rmse"]
    after = report["augmented"]["held_out"]["psi"]["rmse"]
    assert after <= 0.5 * before


def test_augmented_fmu_reproduces_reported_numbers(demo_report) -> None:
    """An independent fmpy run of the written FMU on the log, with nothing but its own start values."""
    out, report = demo_report
    lg = load_log(synth.default_log_path())
    replay = make_replay(lg)
    run = fmu.simulate(lg.time - lg.time[0], replay.u, {}, fmu=out / "trms_augmented.fmu", outputs=replay.channels)
    predicted = np.column_stack([run[c] for c in replay.channels])
    again = metrics(replay.measured, predicted, replay.channels, slice(report["split"]["held_out"]["first_sample"], None),
                    replay.sigma)
    for segment in ("held_out", "whole"):
        for channel in replay.channels:
            for key in ("rmse", "fit_percent", "noise_ratio"):
                assert again[segment][channel][key] == pytest.approx(report["augmented"][segment][channel][key], rel=1e-9)


@pytest.mark.parametrize("content, words", [
    ("time,u_m,u_t,psi\n" + "".join(f"{k*0.01},0,0,0\n" for k in range(300)), "phi"),
    ("time,u_m,u_t,psi,phi\n" + "".join(f"{k*0.01},0,0,{'nan' if k == 150 else 0},0\n" for k in range(300)), "NaN"),
    ("time,u_m,u_t,psi,phi\n" + "".join(f"{k*0.01},0,0,abc,0\n" for k in range(300)), "non-numeric"),
    ("time,u_m,u_t,psi,phi\n" + "".join(f"{0.01*(k if k != 100 else 99)},0,0,0,0\n" for k in range(300)), "duplicated timestamp"),
    ("time,u_m,u_t,psi,phi\n" + "".join(f"{k*0.01},0,0,0,0\n" for k in range(50)), "too short"),
    ("time,u_m,u_t,psi,phi\n" + "".join(f"{k*0.01},0,0,{30*np.sin(k/10):.4f},0\n" for k in range(300)), "degrees"),
])
def test_bad_data_one_line_exit_2_nothing_written(tmp_path: Path, content: str, words: str) -> None:
    log = tmp_path / "bad.csv"
    log.write_text(content)
    out = tmp_path / "out"
    proc = run_cli("diagnose", str(log), "--out", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words.lower() in lines[0].lower(), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


def test_missing_file(tmp_path: Path) -> None:
    proc = run_cli("diagnose", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "nope.csv" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_real_tras_pitch_shows_a_softening_stiffness(built, tmp_path: Path) -> None:
    """The measured free response (yaw held, rotors off, degrees, arbitrary encoder zero): its
    period falls with the amplitude faster than gravity alone allows, which the diagnosis must
    name as the pitch cubic stiffness with a softening (negative) coefficient, and which must
    at least halve the held-out error of the calibrated paper model. The held-out residual is
    still many times the noise, at the oscillation frequency: the verdict says the effect
    explains only part of it and names what remains, rather than ``effect_found``."""
    log = TRAS_LOGS / "pitch_free_response.mat"
    proc = run_cli("diagnose", str(log), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    ratio = report["augmented"]["held_out"]["psi"]["rmse"] / report["noise_sigma"]["psi"]
    if ratio > 3.0:
        assert report["verdict"] == "partially_explained", report["statement"]
        assert "dominant frequency" in report["signature"] and "structure remains" in report["statement"]
    else:
        assert report["verdict"] == "effect_found", report["statement"]
    assert report["nominal"]["refitted"] == ["G_c", "G_s", "f_vpsi", "f_cpsi"]  # not I_psi: rotors off
    assert report["effects"][0]["name"] == "pitch_cubic_stiffness"
    assert report["effects"][0]["parameters"]["C_psi3"] < 0
    assert report["augmented"]["held_out"]["psi"]["rmse"] <= 0.5 * report["baseline"]["held_out"]["psi"]["rmse"]
