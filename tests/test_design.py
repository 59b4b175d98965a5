"""``trms design`` (docs/design.md): the T-optimal criterion, the key case of a dead zone against a
rotor Coulomb friction on a log whose main command never goes below the dead zone, the limits, the
no-useful-design path and bad input.

A 10 s synthetic log (100 Hz, multisine: u_m in [0.7, 1.7], dead zone 0.12 on the main motor)
and a report.json written here with the fields trms design reads, so no diagnosis has to run:
its alternatives are the true dead zone and a rotor Coulomb friction that trms design refits to
it on the log's input (the nominal parameters are not refitted: ``"refitted": []``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from trms.cli.main import main
from trms.data import synth
from trms.data.logs import ExperimentConfig, load_log
from trms.data.synth import SynthSpec
from trms.model.description import default_parameters
from trms.pipeline.design.criterion import Refit, Rival, outputs, refit, rms_sigma, run
from trms.pipeline.design.files import JSON_NAME, PNG_NAME
from trms.pipeline.design.limits import SAFE_MARGIN
from trms.pipeline.design.plan import threshold
from trms.pipeline.design.rivals import _effect_params, from_report
from trms.pipeline.design.search import Score, Space, optimise
from trms.pipeline.design.signal import HeldLevels, Multisine
from trms.runtime.rest import rest_state

DEAD_ZONE = 0.12
SIGMA = 2e-4  # rad, the log's angle noise
#: A small search: 4 starts and 12 evaluations of 10 s runs, a few seconds.
SMALL = ["--starts", "4", "--evaluations", "12", "--seed", "0"]


@pytest.fixture(autouse=True, scope="module")
def _core_built(built: object) -> None:
    """The C core library must be current."""


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "dz.csv"
    spec = SynthSpec(duration=10.0, sample_rate=100.0, excitation="multisine", seed=0,
                     effects={"input_deadzone": {"u_dz_m": DEAD_ZONE}})
    synth.write_log(synth.synthesize(spec), path)
    return path


def _report(folder: Path, log: Path, alternatives: list[dict[str, object]]) -> Path:
    """A report.json with what trms design reads of a diagnosis."""
    folder.mkdir()
    values = {k: v for k, v in {**default_parameters(), "u_dz_m": DEAD_ZONE}.items() if not isinstance(v, bool)}
    report = {"log": str(log), "rig": {"rig": "trms"}, "verdict": "ambiguous" if alternatives else "effect_found",
              "channels": ["psi", "phi"], "noise_sigma": {"psi": SIGMA, "phi": SIGMA}, "parameters": values,
              "nominal": {"refitted": []}, "alternatives": alternatives}
    (folder / "report.json").write_text(json.dumps(report), encoding="utf-8")
    return folder


RIVALS = [{"names": ["input_deadzone"], "parameters": {"u_dz_m": DEAD_ZONE, "u_dz_t": 0.0}},
          {"names": ["rotor_coulomb_friction"], "parameters": {"f_cm": 2e-3, "f_ct": 0.0}}]


@pytest.fixture(scope="module")
def ambiguous(log: Path) -> Path:
    return _report(log.parent / "ambiguous", log, RIVALS)


def _state(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(folder.rglob("*"))}


def _dead_zone(u_dz_m: float) -> Rival:
    values = {**default_parameters(), "u_dz_m": u_dz_m}
    return Rival(("input_deadzone",), values, _effect_params(("input_deadzone",), values), ())


# ---- the criterion ------------------------------------------------------------------------------

def test_criterion_is_zero_when_the_rivals_are_one_model(log: Path) -> None:
    """The same model is 0 apart exactly; started 20 % off, the refit recovers it: on a residual
    that vanishes at the optimum Gauss-Newton converges to it (the finite-difference Jacobian only
    slows it), so the refit ends at least three decades below the start, and below 1e-3 sigma."""
    lg = load_log(log)
    t, u = lg.time, np.column_stack([lg.channels["u_m"], lg.channels["u_t"]])
    a = _dead_zone(DEAD_ZONE)
    start = rest_state(a.values)
    target = outputs(run(a.values, start, t, u), ("psi", "phi"))
    sigma = np.full(2, SIGMA)
    same = refit(a, a, target, start, t, u, ("psi", "phi"), sigma)
    assert same.rms == 0.0
    off = refit(a, _dead_zone(0.8 * DEAD_ZONE), target, start, t, u, ("psi", "phi"), sigma)
    assert off.rms_before > 1.0, off
    assert off.rms <= min(1e-3 * off.rms_before, 1e-3), off


def _reversal_refit(ambiguous: Path) -> Refit:
    """The friction rival refitted to the dead zone's run from rest on a main command stepped
    from 1.2 V through zero to -0.6 V at 5 s, the tail off."""
    ctx = from_report(ambiguous)
    a, b = ctx.rivals
    t = np.arange(1001) * 0.01
    u = np.column_stack([np.where(t < 5.0, 1.2, -0.6), np.zeros_like(t)])
    start = rest_state(a.values)
    target = outputs(run(a.values, start, t, u), ctx.channels)
    return refit(a, b, target, start, t, u, ctx.channels, ctx.sigma)


def test_criterion_is_positive_for_a_separable_pair(log: Path, ambiguous: Path) -> None:
    """A main command stepped through zero reverses the rotor: the dead zone's rotor coasts, the
    Coulomb friction's stops; no friction level makes one the other. The refit never ends above
    where it starts."""
    d = _reversal_refit(ambiguous)
    assert threshold(1001, 2) < d.rms <= d.rms_before, d


def test_the_threshold_is_what_the_joint_diagnosis_can_tell_apart() -> None:
    """Two models D sigmas apart on N held-out samples: their MSE gap D^2 has the standard error
    2 D / sqrt(N), so it reaches 3 standard errors at D = 6 / sqrt(N), and the threshold asks
    twice that. A 20 s run at 100 Hz on psi and phi holds 0.4 * 2001 * 2 = 1600.8 held-out
    values: 12 / 40.01 = 0.2999 sigmas; four times the samples halve it."""
    assert threshold(2001, 2) == pytest.approx(12.0 / math.sqrt(1600.8), rel=1e-12)
    assert threshold(2001, 2) == pytest.approx(0.2999, abs=1e-4)
    assert threshold(8001, 2) == pytest.approx(threshold(2001, 2) / 2.0, rel=1e-3)


def test_the_refit_with_analytic_columns_ends_where_differences_end(ambiguous: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The rival's refit takes its Jacobian from one sensitivity run: it ends at the optimum the
    all-differences refit ends at, so the separation, a minimum and stationary there, agrees to
    second order (1e-3 relative)."""
    import trms.pipeline.design.criterion as criterion

    analytic = _reversal_refit(ambiguous)
    monkeypatch.setattr(criterion, "_sensitivities", lambda *args: {})
    differences = _reversal_refit(ambiguous)
    assert analytic.rms == pytest.approx(differences.rms, rel=1e-3)


def test_the_commands_file_holds_the_optimised_switches_at_the_logs_own_rate() -> None:
    """A 1 kHz log is fitted at 200 Hz: the file at 1 kHz holds the same levels and switches, so
    every fifth sample is the optimised command."""
    family = HeldLevels(4, 8.0, 0.005, (1.0, 1.0))
    z = np.random.default_rng(3).random(family.dimension)
    fine = family.sampled(z, 0.001)
    assert fine.shape == (8001, 2)
    np.testing.assert_array_equal(fine[::5], family.commands(z))
    assert set(map(tuple, fine)) == set(map(tuple, family.levels(z)))


def test_a_multisine_stays_within_the_bounds_and_holds_its_samples_on_a_faster_grid() -> None:
    """Offset plus amplitude never exceeds u_max (|c| + z (u_max - |c|) <= u_max), on any point of
    the box; on a 1 kHz file each 200 Hz design sample is held for five samples, as the core holds
    it, so the file plays what was simulated."""
    family = Multisine(8.0, 0.005, (2.5, 1.5))
    rng = np.random.default_rng(4)
    for z in [*rng.random((50, family.dimension)), np.ones(family.dimension), np.zeros(family.dimension)]:
        u = family.commands(z)
        assert np.all(np.abs(u) <= np.array([2.5, 1.5])), z
    z = rng.random(family.dimension)
    coarse, fine = family.commands(z), family.sampled(z, 0.001)
    assert fine.shape == (8001, 2)
    np.testing.assert_array_equal(fine, coarse[np.arange(8001) // 5])


def test_a_multisine_oscillates_at_its_frequency_and_rests_when_drawn_to_zero() -> None:
    """Both sines at the band's top: the spectrum of the main command peaks there, to one DFT bin
    (1 / duration); drawn towards rest by a factor 0, both commands are zero."""
    family = Multisine(20.0, 0.01, (2.5, 2.5))
    z = np.array([0.5, 1.0, 1.0, 1.0, 0.5, 0.5, 0.2, 0.3, 0.4, 0.5])
    u = family.commands(z)[:, 0]
    spectrum = np.abs(np.fft.rfft(u - u.mean()))
    peak = np.fft.rfftfreq(len(u), 0.01)[np.argmax(spectrum)]
    assert abs(peak - family.band[1]) <= 1.0 / 20.0
    assert np.max(np.abs(u)) == pytest.approx(2.5, abs=1e-6)  # the peak is the amplitude: u_max at zero offset
    np.testing.assert_array_equal(family.commands(family.towards_rest(z, 0.0)), 0.0)


def test_a_signal_family_is_one_of_the_named_ones() -> None:
    from trms.pipeline.design.rivals import DesignError
    from trms.pipeline.design.signal import families

    assert [f.name for f in families("auto", 4, 10.0, 0.01, (1.0, 1.0))] == ["levels", "multisine"]
    with pytest.raises(DesignError, match="signal family 'sines': one of auto, levels, multisine"):
        families("sines", 4, 10.0, 0.01, (1.0, 1.0))


def test_the_search_refines_the_family_whose_start_is_best() -> None:
    """Two spaces whose optimum is 1 in the first and 2 in the second: the starts take them in
    turn, the local search runs in the second, and the leaders name their spaces."""
    def space(name: str, height: float, where: float) -> Space:
        return Space(name, 2, lambda z: Score(height - float(np.sum((z - where) ** 2)), 0.0), lambda z: 0.0,
                     lambda z, factor: z)
    search = optimise([space("a", 1.0, 0.2), space("b", 2.0, 0.7)], starts=4, evaluations=40, seed=0,
                      progress=lambda event: None)
    assert [k for k, _, _ in search.tried[:4]] == [0, 1, 0, 1]
    assert search.best_space == 1 and all(k == 1 for k, _, _ in search.tried[4:])
    assert search.best is not None and search.best.value > 2.0 - 0.01
    assert "of the b" in search.stopped or "budget" in search.stopped
    assert search.leaders(2)[0][0] == 1


# ---- the key case -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def designed(ambiguous: Path) -> tuple[Path, dict]:
    out = ambiguous.parent / "next" / "next_run.csv"
    out.parent.mkdir()
    assert main(["design", str(ambiguous), "--out", str(out), "--u-max-t", "1.0", *SMALL]) == 0
    return out, json.loads((out.parent / JSON_NAME).read_text())


def _simulated(ambiguous: Path, out: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Both rivals on the written commands, from the rest of the first (the criterion's start)."""
    ctx = from_report(ambiguous)
    a, b = ctx.rivals
    commands = load_log(out, config=ExperimentConfig(locked="both"))
    t, u = commands.time, np.column_stack([commands.channels["u_m"], commands.channels["u_t"]])
    start = rest_state(a.values)
    ra, rb = run(a.values, start, t, u), run(b.values, start, t, u)
    return u, np.column_stack([ra["psi"], rb["psi"]]), np.column_stack([ra["phi"], rb["phi"]]), \
        outputs(ra, ctx.channels) - outputs(rb, ctx.channels)


def test_the_design_separates_what_the_log_cannot(log: Path, ambiguous: Path, designed: tuple[Path, dict]) -> None:
    """On the log (u_m >= 0.7 > the dead zone) the refitted friction reproduces the dead zone to a
    fraction of a sigma; the designed run separates them by at least its threshold and by more than
    the log does. Independently, the rivals simulated on next_run.csv differ by at least the
    criterion: the refit that the criterion adds starts there and never ends above it."""
    lg = load_log(log)
    assert float(np.min(lg.channels["u_m"])) > 0.5
    out, record = designed
    assert record["useful"] and record["separation_sigma"] >= record["threshold_sigma"] > 0.0
    assert record["log_input_separation_sigma"] < 1.0
    assert record["separation_sigma"] > record["log_input_separation_sigma"]
    assert (out.parent / PNG_NAME).stat().st_size > 0
    _, _, _, difference = _simulated(ambiguous, out)
    raw = rms_sigma(difference, np.full(2, SIGMA))
    a_true = record["refits"][0]
    assert raw == pytest.approx(a_true["separation_before_refit_sigma"], rel=1e-9)
    assert raw >= record["separation_sigma"]


def test_the_design_keeps_both_predictions_within_the_limits(ambiguous: Path, designed: tuple[Path, dict]) -> None:
    out, record = designed
    u, psi, phi, _ = _simulated(ambiguous, out)
    limits = record["limits"]
    assert limits["u_max_t"] == 1.0 and np.max(np.abs(u[:, 1])) <= 1.0
    assert np.max(np.abs(u[:, 0])) <= limits["u_max_m"] == default_parameters()["u_max"]
    values = default_parameters()
    assert limits["pitch_range"] == pytest.approx([values["psi_min"] + SAFE_MARGIN, values["psi_max"] - SAFE_MARGIN])
    low, high = limits["pitch_range"]
    assert low <= psi.min() and psi.max() <= high
    low, high = limits["yaw_range"]
    assert low <= phi.min() and phi.max() <= high


def test_the_same_seed_gives_the_same_design(ambiguous: Path, tmp_path: Path) -> None:
    """Two small searches with one seed: the same evaluations, the same levels, the same files."""
    records = []
    for name in ("first", "second"):
        (tmp_path / name).mkdir()
        out = tmp_path / name / "next_run.csv"
        assert main(["design", str(ambiguous), "--out", str(out), "--starts", "2", "--evaluations", "3"]) == 0
        record = json.loads((out.parent / JSON_NAME).read_text())
        del record["optimiser"]["seconds"]
        records.append(record)
    assert records[0] == records[1]


# ---- no useful design, bad input ----------------------------------------------------------------

def test_no_useful_design_writes_the_record_only(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Two dead zones: the refit of one recovers the other on any input, so nothing separates them."""
    same = _report(tmp_path / "same", log, [RIVALS[0], {"names": ["input_deadzone"],
                                                       "parameters": {"u_dz_m": 0.1, "u_dz_t": 0.0}}])
    out = tmp_path / "plan" / "next_run.csv"
    out.parent.mkdir()
    assert main(["design", str(same), "--out", str(out), "--starts", "2", "--evaluations", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert sum(line.startswith("no useful design") for line in lines) == 1
    assert sorted(p.name for p in out.parent.iterdir()) == [JSON_NAME]
    record = json.loads((out.parent / JSON_NAME).read_text())
    assert not record["useful"] and record["separation_sigma"] < record["threshold_sigma"] and record["files"] == {}


def _refused(argv: list[str], folder: Path, capsys: pytest.CaptureFixture, phrase: str) -> None:
    before = _state(folder)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("trms design: error:") and phrase in err[0], err
    assert _state(folder) == before


def test_bad_input_is_one_line_and_writes_nothing(log: Path, ambiguous: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    out = str(tmp_path / "next_run.csv")
    _refused(["design", str(tmp_path / "missing"), "--out", out], tmp_path, capsys, "neither a report folder")
    plain = _report(tmp_path / "plain", log, [])
    _refused(["design", str(plain), "--out", out], tmp_path, capsys, "no alternatives")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "report.json").write_text('{"log": 1}\n')
    _refused(["design", str(tmp_path / "junk"), "--out", out], tmp_path, capsys, "not a trms diagnose report")
    odd = _report(tmp_path / "odd", log, [RIVALS[0], {"names": ["no_such_effect"], "parameters": {}}])
    _refused(["design", str(odd), "--out", out], tmp_path, capsys, "unknown effect 'no_such_effect'")
    _refused(["design", str(log), "--out", out], tmp_path, capsys, "--between")
    _refused(["design", str(ambiguous), "--out", out, "--rig", "tras"], tmp_path, capsys, "the report's")
    _refused(["design", str(log), "--between", "input_deadzone", "no_such_effect", "--out", out], tmp_path, capsys,
             "unknown effect 'no_such_effect'")
    _refused(["design", str(ambiguous), "--out", out, "--u-max-m", "9"], tmp_path, capsys, "above the model's u_max")
    _refused(["design", str(log), "--rig", "tras", "--between", "input_deadzone", "cable_cubic_stiffness", "--out", out],
             tmp_path, capsys, "not observable")
    (tmp_path / "next_run.csv").write_text("mine\n")
    _refused(["design", str(ambiguous), "--out", out], tmp_path, capsys, "trms did not write it")
    (tmp_path / "design.json").write_text("{}\n")
    _refused(["design", str(ambiguous), "--out", str(tmp_path / "other.csv")], tmp_path, capsys,
             "trms did not write it")
    _refused(["design", str(ambiguous), "--out", str(tmp_path / "design.csv")], tmp_path, capsys, "sidecar")


def test_between_fits_both_effects_to_the_log_first(log: Path, tmp_path: Path) -> None:
    """``--between`` on the log itself: each effect fitted with the nominal parameters the log
    determines. Both explain the log, so on its input they are within a fraction of a sigma;
    the designed run, if useful, separates them by more than that."""
    out = tmp_path / "next_run.csv"
    assert main(["design", str(log), "--between", "input_deadzone", "rotor_coulomb_friction", "--out", str(out),
                 "--u-max-t", "1.0", "--starts", "3", "--evaluations", "6"]) == 0
    record = json.loads((tmp_path / JSON_NAME).read_text())
    assert [a["names"] for a in record["alternatives"]] == [["input_deadzone"], ["rotor_coulomb_friction"]]
    assert record["alternatives"][0]["parameters"]["u_dz_m"] > 0.0  # not its truth: the log cannot pin it
    assert record["alternatives"][0]["nominal"], "the nominal parameters the log determines are refitted"
    assert record["log_input_separation_sigma"] < 1.0
    assert out.exists() == record["useful"]
    if record["useful"]:
        assert record["separation_sigma"] > record["log_input_separation_sigma"]


def test_no_input_within_the_limits_is_no_design(ambiguous: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    """A pitch range that excludes the beam's rest (-0.51 rad): every candidate is infeasible,
    none is clipped into the range, and nothing but the record is written."""
    out = tmp_path / "next_run.csv"
    assert main(["design", str(ambiguous), "--out", str(out), "--pitch-range", "0.5", "0.6",
                 "--starts", "2", "--evaluations", "3"]) == 0
    assert "no input within the limits" in capsys.readouterr().out
    record = json.loads((tmp_path / JSON_NAME).read_text())
    assert not record["useful"] and record["separation_sigma"] is None and not out.exists()


def test_a_rerun_replaces_its_own_files_and_leaves_no_stale_run(log: Path, designed: tuple[Path, dict],
                                                               tmp_path: Path) -> None:
    """The files of an earlier design (their hashes in its design.json) are replaced; when the new
    design is not useful, the earlier CSV and plot go, so the record never sits beside a stale run."""
    out, _ = designed
    for name in (out.name, JSON_NAME, PNG_NAME):
        (tmp_path / name).write_bytes((out.parent / name).read_bytes())
    same = _report(tmp_path / "same", log, [RIVALS[0], {"names": ["input_deadzone"],
                                                       "parameters": {"u_dz_m": 0.1, "u_dz_t": 0.0}}])
    assert main(["design", str(same), "--out", str(tmp_path / out.name), "--starts", "2", "--evaluations", "3"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([JSON_NAME, "same"])
    assert not json.loads((tmp_path / JSON_NAME).read_text())["useful"]


class _Replay:
    """What :func:`nested_rival` reads of a replay: the channels' noise sigmas."""

    sigma = np.array([1e-3, 2e-3])


def test_a_rival_fitted_as_the_baseline_is_nested_and_only_the_other_is_true() -> None:
    """A rival whose log prediction is the baseline's within one unit of chi-square (400 samples of
    two channels 0.03 sigma apart: 800 * 0.03^2 = 0.72) is nested; the criterion is then the direction with the
    other one true, however small the nested one's own direction (zero, as it must be)."""
    from trms.pipeline.design.rivals import Context, DesignError, nested_rival

    base = np.zeros((400, 2))
    near = base + 0.03 * _Replay.sigma
    far = base + 0.2 * _Replay.sigma  # chi-square 800 * 0.04 = 32
    assert nested_rival(_Replay(), base, [far, near]) == 1
    assert nested_rival(_Replay(), base, [near, far]) == 0
    assert nested_rival(_Replay(), base, [far, far]) is None
    with pytest.raises(DesignError, match="nothing to separate"):
        nested_rival(_Replay(), base, [near, near])
    refits = (Refit("A", "B", 2.5, 9.0, {}, 1, ""), Refit("B", "A", 0.0, 9.0, {}, 1, ""))
    ctx = Context(None, (None, None), ("psi", "phi"), _Replay.sigma, False, "", 0.01)  # type: ignore[arg-type]
    assert ctx.criterion(refits) == 0.0
    assert dataclasses.replace(ctx, nested=1).criterion(refits) == 2.5
    assert dataclasses.replace(ctx, nested=0).criterion(refits[::-1]) == 2.5
    assert dataclasses.replace(ctx, unseen=("A", "B")).criterion(refits) == 2.5  # neither shown: the larger


def test_an_effect_the_log_does_not_show_is_designed_for_at_its_detection_limit(tmp_path: Path) -> None:
    """On a clean log neither a pitch drag nor a Stribeck friction shows (neither fit gains the
    likelihood-ratio quantile over the baseline), so ``--between`` takes both at the magnitude the
    log would have shown at UNSEEN_Z standard errors, and the criterion is the larger direction.
    The drag's limit is checked against its definition, independently of the projection that
    computed it: the nominal refit (the parameters the log determines and the start states, the
    effect at no excess) of the drag's noise-free prediction at its limit leaves a chi-square of
    UNSEEN_Z^2 on the log. Bounds: a nonlinear refit may absorb a little more or less than the
    linear projection, second order in a change of 2 sigmas (a few per cent)."""
    from trms.identify.discovery.candidates import log_setting, nominal_param, nuisance_names
    from trms.identify.discovery.shooting import fit_params, simulate_log
    from trms.identify.replay import make_replay
    from trms.model.rigs import resolve_inputs
    from trms.pipeline.design.rivals import UNSEEN_Z, from_log

    path = tmp_path / "clean.csv"
    synth.write_log(synth.synthesize(SynthSpec(duration=10.0, sample_rate=100.0, excitation="multisine", seed=0)),
                    path)
    ctx = from_log(path, ["pitch_quadratic_drag", "stribeck_friction"], resolve_inputs())
    assert ctx.unseen == ("pitch_quadratic_drag", "stribeck_friction") and ctx.nested is None
    drag = ctx.rivals[0]
    assert drag.values["c_dpsi"] > 0.0
    replay = make_replay(ctx.log)
    target = simulate_log(replay, drag.values)
    base = {**drag.values, "c_dpsi": 0.0}
    params = [nominal_param(n, float(base[n])) for n in (*(p.name for p in drag.nominal),
                                                         *nuisance_names(log_setting(replay)))]
    fitted = fit_params(lambda v: simulate_log(replay, {**base, **v}), target, params,
                        {p.name: float(base[p.name]) for p in params}, weights=1.0 / replay.sigma, max_nfev=50)
    chi2 = 2.0 * fitted.cost
    assert 0.9 * UNSEEN_Z ** 2 <= chi2 <= 1.1 * UNSEEN_Z ** 2, chi2


def test_a_fit_that_gains_only_through_the_nominal_parameters_does_not_show_its_effect(tmp_path: Path) -> None:
    """The log shows an effect only when both its fit's chi-square gain over the baseline and the
    Wald statistic of its magnitude pass the quantile (4 for one magnitude). On a clean log, with
    the drag's detection limit ``L`` (2 standard errors, so the Wald statistic at ``k L`` is
    ``(2 k)^2``): a drag fitted to zero is not shown whatever the gain (a baseline that stopped
    short of its optimum lets the nominal parameters alone gain: 15 to 1 269 on the pair family's
    Stribeck logs), and its limit is then the same ``L``; a drag at ``3 L`` (Wald 36) is shown
    with a gain above 4 and not with a gain below it (a fit gone astray); one at ``L / 2``
    (Wald 1) is not shown."""
    from trms.identify.discovery.candidates import log_setting, nuisance_names
    from trms.identify.replay import make_replay
    from trms.model.rigs import resolve_inputs
    from trms.pipeline.design.rivals import from_log, showing

    path = tmp_path / "clean.csv"
    synth.write_log(synth.synthesize(SynthSpec(duration=10.0, sample_rate=100.0, excitation="multisine", seed=0)),
                    path)
    ctx = from_log(path, ["pitch_quadratic_drag", "stribeck_friction"], resolve_inputs())
    drag = ctx.rivals[0]
    limit = float(drag.values["c_dpsi"])
    replay = make_replay(ctx.log)
    nominal = [*(p.name for p in drag.nominal), *nuisance_names(log_setting(replay))]

    def at(c_dpsi: float, gain: float) -> float | None:
        """The drag's limit when the log does not show it at ``c_dpsi`` with ``gain``, else None."""
        shown = showing(replay, dataclasses.replace(drag, values={**drag.values, "c_dpsi": c_dpsi}), nominal, gain)
        assert shown.limit is not None
        return None if shown.shown else float(shown.limit.values["c_dpsi"])

    assert at(0.0, 1e3) == pytest.approx(limit, rel=1e-9)
    assert at(3.0 * limit, 1e3) is None
    assert at(3.0 * limit, 3.9) == pytest.approx(limit, rel=1e-9)
    assert at(0.5 * limit, 1e3) == pytest.approx(limit, rel=1e-9)
