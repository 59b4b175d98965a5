"""Several logs in one diagnosis (docs/measured-data.md#several-logs-in-one-diagnosis): the joint
fit shares the physical parameters and keeps each log's initial states; one log is diagnosed as
before; bad input is one line, exit 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from trms.cli.main import main
from trms.data.logs import ExperimentConfig
from trms.data.synth.measure import synthesize
from trms.data.synth.spec import SynthSpec
from trms.identify.discovery.candidates import nominal_param
from trms.identify.joint import joint_fit, local_name, set_params
from trms.identify.joint_choice import Proposal, agreement, choose
from trms.identify.replay import Replay, make_replay
from trms.pipeline.diagnose import diagnose

TRUE_F_VPSI = 0.003
NOMINAL_F_VPSI = 0.0024


def _replay(seed: int, rate: float, locked: str | None = None, start: dict[str, float] | None = None,
            f_vpsi: float = TRUE_F_VPSI) -> Replay:
    spec = SynthSpec(duration=8.0, sample_rate=rate, excitation="prbs", seed=seed, locked=locked,
                     start=start or {}, parameters={"f_vpsi": f_vpsi})
    return make_replay(synthesize(spec).as_log(f"s{seed}.csv", ExperimentConfig(locked=locked)))


def test_a_shared_parameter_is_recovered_better_from_two_logs_each_with_its_own_start() -> None:
    """Two logs of different configuration (free beam; yaw locked, beam started at -0.3 rad)
    and sample rate: the pitch friction fitted on both has a smaller standard error than on
    either alone, lies within its standard errors of the truth, and each log's start is its own."""
    free = _replay(1, 100.0)
    locked = _replay(2, 200.0, locked="yaw", start={"psi": -0.3})
    assert free.channels == ("psi", "phi") and locked.channels == ("psi",)
    shared = [nominal_param("f_vpsi", NOMINAL_F_VPSI)]
    alone = [joint_fit([r], shared, {}, [r.base]) for r in (free, locked)]
    both = joint_fit([free, locked], shared, {}, [free.base, locked.base])
    se = both.standard_errors()["f_vpsi"]
    assert se < min(a.standard_errors()["f_vpsi"] for a in alone)
    assert abs(both.shared_values()["f_vpsi"] - TRUE_F_VPSI) < 4.0 * se
    for k, true_start in enumerate((0.0, -0.3)):
        name = local_name(k, "psi_start")
        assert abs(both.result.values[name] - true_start) < 4.0 * both.result.stderr[name] + 1e-3
        assert both.values[k]["psi_start"] == both.result.values[name]
    assert both.values[1]["lock_phi"] and not both.values[0]["lock_phi"]


def test_the_joint_fit_with_analytic_columns_agrees_with_differences(monkeypatch: pytest.MonkeyPatch) -> None:
    """The joint Jacobian from one sensitivity run per log (the shared columns in every log's
    rows, a log's own starts in its rows alone) reaches the optimum the all-differences fit
    reaches, within a small fraction of each standard error, in fewer simulations."""
    import trms.identify.joint as joint_module

    free = _replay(1, 100.0)
    locked = _replay(2, 200.0, locked="yaw", start={"psi": -0.3})
    shared = [nominal_param("f_vpsi", NOMINAL_F_VPSI), nominal_param("I_psi", 0.068)]
    analytic = joint_fit([free, locked], shared, {}, [free.base, locked.base])
    monkeypatch.setattr(joint_module, "_sensitivities", lambda *args: {})
    differences = joint_fit([free, locked], shared, {}, [free.base, locked.base])
    a, b = analytic.result, differences.result
    assert a.n_simulations < b.n_simulations
    assert set(a.names) == set(b.names) and local_name(1, "psi_start") in a.names
    for n in a.names:
        assert abs(a.values[n] - b.values[n]) <= 0.01 * b.stderr[n], (n, a.values[n], b.values[n], b.stderr[n])


def test_standard_errors_take_each_logs_own_residual_variance() -> None:
    """A second log equal to the first but with its residual about the first's optimum made ten
    times larger (a log the model fits badly): the optimum stays where the first log puts it (its
    gradient there is ten times the first's, zero), so the information of the two logs is
    ``J^T J / s^2 (1 + 1/100)``: with a variance per log the standard error is the first log's
    over sqrt(1.01), with one pooled variance ((1 + 100) / 2 of the first's) it would be
    sqrt(50.5 / 2) = 5.0 times the first's."""
    import copy

    first = _replay(1, 100.0)
    shared = [nominal_param("f_vpsi", NOMINAL_F_VPSI)]
    alone = joint_fit([first], shared, {}, [first.base])
    se_alone = alone.standard_errors()["f_vpsi"]
    # one log: the variance per log is the fit's own (the same s^2 and J, by sensitivities here)
    assert abs(se_alone / alone.result.stderr["f_vpsi"] - 1.0) < 0.01
    worse = copy.copy(first)
    worse.measured = alone.predictions[0] + 10.0 * (first.measured - alone.predictions[0])
    both = joint_fit([first, worse], shared, {}, [alone.values[0], alone.values[0]])
    assert abs(both.shared_values()["f_vpsi"] / alone.shared_values()["f_vpsi"] - 1.0) < 1e-3
    assert abs(both.standard_errors()["f_vpsi"] * (1.01 ** 0.5) / se_alone - 1.0) < 0.02
    assert abs(both.result.stderr["f_vpsi"] / se_alone / (50.5 / 2) ** 0.5 - 1.0) < 0.05


@pytest.mark.parametrize(("second_f_vpsi", "disagree"), [(TRUE_F_VPSI, False), (4 * TRUE_F_VPSI, True)])
def test_logs_that_contradict_each_other_are_told_apart_from_an_average(second_f_vpsi: float,
                                                                        disagree: bool) -> None:
    """Two logs whose pitch friction is the same, or four times larger in the second (another
    rig): fitted alone, each log's held-out residual beats the joint compromise by the acceptance
    rule only when they disagree."""
    first, second = _replay(1, 100.0), _replay(2, 100.0, f_vpsi=second_f_vpsi)
    proposed = Proposal({"f_vpsi": NOMINAL_F_VPSI}, (first.base, second.base), (), {})
    chosen = choose([first, second], proposed).chosen
    agree = agreement([first, second], proposed, chosen)
    assert any(g.disagrees for g in agree) is disagree
    if disagree:
        assert all(g.separate < g.joint for g in agree)


def test_encoder_offsets_are_fitted_per_log_and_physical_effects_once() -> None:
    free = _replay(1, 100.0)
    locked = _replay(2, 100.0, locked="yaw")
    offsets, _ = set_params("sensor_offset", [free, locked], [free.base, locked.base], {})
    assert sorted(p.name for p in offsets) == ["log1.phi_offset", "log1.psi_offset", "log2.psi_offset"]
    drag, _ = set_params("pitch_quadratic_drag", [free, locked], [free.base, locked.base], {})
    assert [p.name for p in drag] == ["c_dpsi"]


def _synth(folder: Path, name: str, *extra: str) -> Path:
    path = folder / name
    assert main(["synth", str(path), "--duration", "8", "--excitation", "prbs", *extra]) == 0
    return path


def _without_timings(report: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in report.items() if k not in ("stage_seconds", "fmu")}


def test_one_log_is_diagnosed_as_before(tmp_path: Path) -> None:
    lg = _synth(tmp_path, "one.csv", "--seed", "4", "--duration", "6")
    assert main(["diagnose", str(lg), "--out", str(tmp_path / "cli"), "--jobs", "1"]) == 0
    diagnose(lg, tmp_path / "lib", jobs=1)
    cli = json.loads((tmp_path / "cli" / "report.json").read_text())
    lib = json.loads((tmp_path / "lib" / "report.json").read_text())
    assert "logs" not in cli
    assert _without_timings(cli) == _without_timings(lib)


def test_two_logs_report_per_log_and_pooled(tmp_path: Path) -> None:
    a = _synth(tmp_path, "a.csv", "--seed", "1")
    b = _synth(tmp_path, "b.csv", "--seed", "2", "--locked", "yaw", "--start", "psi=-0.3")
    out = tmp_path / "joint"
    assert main(["diagnose", str(a), str(b), "--out", str(out), "--jobs", "1"]) == 0
    report = json.loads((out / "report.json").read_text())
    logs = report["logs"]
    assert [Path(e["log"]).name for e in logs] == ["a.csv", "b.csv"]
    assert logs[0]["channels"] == ["psi", "phi"] and logs[1]["channels"] == ["psi"]
    assert logs[1]["config"]["locked"] == "yaw"
    assert abs(logs[1]["initial_state"]["psi_start"] + 0.3) < 0.01
    assert abs(logs[0]["initial_state"]["psi_start"]) < 0.01
    assert "phi_start" not in logs[1]["initial_state"]
    for e in logs:
        assert (out / e["report"]).is_file()
    sets = report["joint"]["sets"]
    assert sets[0]["names"] == [] and report["verdict"]
    assert report["joint"]["pooled_holdout_noise_ratio"]["baseline"] == sets[0]["pooled_holdout_noise_ratio"]
    assert (out / "traces.png").is_file() and (out / "report.md").is_file()
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "default-src 'none'" in page and "data:image/png;base64," in page and "a.csv" in page


def test_the_joint_page_escapes_what_the_logs_bring(two_logs: tuple[Path, Path], tmp_path: Path) -> None:
    """Log names are data: on the joint report.html they are escaped text, never markup."""
    a = two_logs[0].rename(two_logs[0].with_name("<img src=x onerror=alert(1)>.csv"))
    b = two_logs[1].rename(two_logs[1].with_name("b&'q\".csv"))
    out = tmp_path / "joint"
    assert main(["diagnose", str(a), str(b), "--out", str(out), "--jobs", "1"]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "<img src=x" not in page and "&lt;img src=x onerror=alert(1)&gt;.csv" in page
    assert "b&amp;&#39;q&#34;.csv" in page


@pytest.fixture
def two_logs(tmp_path: Path) -> tuple[Path, Path]:
    return _synth(tmp_path, "a.csv", "--seed", "1", "--duration", "2"), \
        _synth(tmp_path, "b.csv", "--seed", "2", "--duration", "2")


def _refused(argv: list[str], out: Path, capsys: pytest.CaptureFixture[str]) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert not out.exists()
    return err


def test_the_same_log_twice_is_refused(two_logs: tuple[Path, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    a, _ = two_logs
    out = tmp_path / "out"
    same = tmp_path / "sub" / ".." / a.name
    err = _refused(["diagnose", str(a), str(same), "--out", str(out)], out, capsys)
    assert "the same log is given twice" in err


def test_a_log_that_cannot_be_loaded_is_refused(two_logs: tuple[Path, Path], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    a, _ = two_logs
    out = tmp_path / "out"
    err = _refused(["diagnose", str(a), str(tmp_path / "missing.csv"), "--out", str(out)], out, capsys)
    assert "missing.csv" in err


@pytest.mark.parametrize("option", [["--config", "x.json"], ["--locked", "yaw"], ["--sample-time", "0.01"]])
def test_options_of_one_experiment_are_refused_with_several_logs(
        option: list[str], two_logs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = two_logs
    out = tmp_path / "out"
    err = _refused(["diagnose", str(a), str(b), "--out", str(out), *option], out, capsys)
    assert option[0] in err and "sidecar" in err


def test_candidates_a_log_saw_gain_without_accepting_are_fitted_jointly() -> None:
    """Held-out gains below discovery's 3 standard errors are proposed from 1 up (two logs at
    z = 2.2 each pool to about 3.1), the largest first, two per log and those within one of the
    second (z is known to about one); a loss, an accepted effect, a generic term and a candidate
    that was never fitted are not."""
    from trms.identify.discovery.results import CandidateScore, Discovery
    from trms.pipeline.multilog import WEAK_PER_LOG, WEAK_TIE, weak_candidates

    def cand(name: str, z: float, gain: float = 0.05, accepted: bool = False) -> CandidateScore:
        return CandidateScore(name, "torque", {}, {"holdout_z": z, "holdout_improvement": gain}, accepted, "")

    found = Discovery("no_significant_effect", (), (
        cand("pitch_quadratic_drag", 2.2), cand("yaw_quadratic_drag", 0.4), cand("stribeck_friction", 1.1),
        cand("pitch_cubic_stiffness", 1.7), cand("cable_cubic_stiffness", 2.5, gain=-0.1),
        cand("input_delay", 9.0, accepted=True), cand("generic_term", 5.0), cand("sensor_offset", float("nan"))),
        {}, None)
    assert [c.name for c in weak_candidates(found)] == ["pitch_quadratic_drag", "pitch_cubic_stiffness",
                                                        "stribeck_friction"]
    assert WEAK_PER_LOG == 2 and WEAK_TIE == 1.0
    tied = Discovery("unexplained_residual", (), (
        cand("input_saturation", 13.33), cand("input_deadzone", 13.27), cand("rotor_coulomb_friction", 12.93),
        cand("input_delay", 12.2), cand("yaw_quadratic_drag", 13.3, gain=-0.001)), {}, None)
    assert [c.name for c in weak_candidates(tied)] == ["input_saturation", "input_deadzone", "rotor_coulomb_friction"]


def test_a_generic_term_the_fit_segment_supports_is_proposed_whatever_its_held_out_said() -> None:
    """The generic term is proposed by its fit segment's BIC (at least WEAK_BIC lower), not by its
    held-out gain: a short log's held-out segment is an extrapolation its fit never saw."""
    from trms.identify.discovery.results import CandidateScore, Discovery
    from trms.pipeline.multilog import WEAK_BIC, weak_candidates

    def generic(bic: float, z: float) -> CandidateScore:
        return CandidateScore("generic_term", "generic", {"g_phi_sinphi": 3e-4, "g_phi_cosphi": 1.4e-4},
                              {"holdout_z": z, "holdout_improvement": -0.17, "bic_delta": bic}, False, "")

    assert WEAK_BIC == 10.0
    for bic, z, proposed in ((-52.7, -0.9, True), (-10.0, -3.0, True), (-9.9, 5.0, False), (3.0, 5.0, False)):
        found = Discovery("unexplained_residual", (), (generic(bic, z),), {}, None)
        assert bool(weak_candidates(found)) == proposed, (bic, z)


def test_the_joint_choice_prefers_a_catalog_set_the_generic_one_does_not_clearly_beat() -> None:
    """As in discovery: the generic set replaces the best catalog set only by the acceptance rule
    (10 % lower pooled held-out RMS and 3 standard errors); short of that the catalog set is
    chosen, and the generic set is not its rival."""
    from trms.identify.joint_choice import SetFit, _preferred

    rng = np.random.default_rng(3)
    noise = rng.standard_normal((4000, 1))

    def fitted(names: tuple[str, ...], scale: float) -> SetFit:
        return SetFit(names, object(), (), scale * noise)  # type: ignore[arg-type]

    drag = fitted(("yaw_quadratic_drag",), 1.50)
    assert _preferred([drag, fitted(("generic_term",), 1.45)]) is drag  # 3 % better: not enough
    better = fitted(("generic_term",), 1.20)  # 20 % lower on the same residual: far beyond 3 SE
    assert _preferred([drag, better]) is better
    assert _preferred([fitted(("generic_term",), 2.0)]).names == ("generic_term",)
    assert _preferred([]) is None


def test_a_generic_term_is_fitted_jointly_as_the_terms_the_logs_chose() -> None:
    """A set with the generic term is fitted on all the logs: its parameters are the bases some
    log's diagnosis chose (those the proposal holds) that some log observes, started at the
    proposal's values; a yaw basis is kept though one log has the yaw locked, since the other
    observes it, and nothing is held fixed."""
    free = _replay(1, 100.0)
    locked = _replay(2, 200.0, locked="yaw")
    start = {"g_phi_sinphi": 3e-4, "g_phi_cosphi": 1.5e-4, "g_psi_psidot": -1e-3, "f_cm": 1e-3}
    params, held = set_params("generic_term", [locked, free], [locked.base, free.base], start)
    assert {p.name: p.grid for p in params} == {"g_phi_sinphi": (3e-4,), "g_phi_cosphi": (1.5e-4,),
                                                "g_psi_psidot": (-1e-3,)}
    assert held == {}
    only_locked, _ = set_params("generic_term", [locked], [locked.base], start)
    assert [p.name for p in only_locked] == ["g_psi_psidot"]
