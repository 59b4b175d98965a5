"""Writing a synthesized log: the CSV or ``.mat`` file, its loader sidecar and its truth file, none
replacing a file trms did not write; and the bundled demo log (``python/trms/data/demo_log.csv``)."""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from trms.data.logs import SIGN_FLIPPED_CHANNELS, ExperimentConfig, find_sidecar
from trms.data.synth.measure import SynthLog, _angles, synthesize
from trms.data.synth.spec import STRUCTURES, U_DECIMALS, Measurement, SynthError, SynthSpec, logger
from trms.model import effects
from trms.outputs import atomic_write, check_file

#: Version of the truth-file layout.
TRUTH_FORMAT = 1
_ANGLE_UNITS = {"rad": 1.0, "deg": 180.0 / math.pi}
_SPEED_UNITS = {"rad/s": 1.0, "rpm": 30.0 / math.pi}
FORMATS = ("csv", "mat")
#: Name of the Simulink Structure With Time in a .mat log.
MAT_VARIABLE = "trms_log"


@dataclass(frozen=True)
class LogFormat:
    """How a log is written: file format, units, sign convention and what the sidecar declares."""

    fmt: str = "csv"
    angle_unit: str = "rad"
    speed_unit: str = "rad/s"
    rig_sign_convention: bool = False
    declare_offsets: bool = False
    units_in_sidecar: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("fmt", FORMATS), ("angle_unit", tuple(_ANGLE_UNITS)),
                              ("speed_unit", tuple(_SPEED_UNITS))):
            if getattr(self, name) not in allowed:
                raise SynthError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for name in ("rig_sign_convention", "declare_offsets", "units_in_sidecar"):
            if not isinstance(getattr(self, name), bool):
                raise SynthError(f"{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class WrittenLog:
    log: Path
    truth: Path
    sidecar: Path | None


def truth_path(log_path: Path) -> Path:
    """``run.csv`` -> ``run.truth.json`` (not a name :func:`trms.data.logs.find_sidecar` looks at)."""
    return log_path.with_name(log_path.stem + ".truth.json")


def sidecar_path(log_path: Path) -> Path:
    """``run.csv`` -> ``run.csv.json``, the first name :func:`trms.data.logs.find_sidecar` tries."""
    return log_path.with_name(log_path.name + ".json")


@dataclass(frozen=True)
class _Column:
    name: str
    unit: str  # as written; "" for SI
    values: np.ndarray
    fmt: str


def _columns(log: SynthLog, out: LogFormat) -> list[_Column]:
    """The written columns: unit conversion and the rig's signs applied."""
    sign = {ch: -1.0 if out.rig_sign_convention and ch in SIGN_FLIPPED_CHANNELS else 1.0
            for ch in ("u_m", "u_t", *log.measured)}
    command = "pwm" if log.spec.profile.pwm_inputs else ""  # a PWM duty, not the paper's volts
    columns = [_Column("time", "", log.time, "%.12g"),
               _Column("u_m", command, sign["u_m"] * log.u[:, 0] + 0.0, f"%.{U_DECIMALS}f"),
               _Column("u_t", command, sign["u_t"] * log.u[:, 1] + 0.0, f"%.{U_DECIMALS}f")]
    for channel, values in log.measured.items():
        is_angle = channel in ("psi", "phi")
        unit = out.angle_unit if is_angle else out.speed_unit
        factor = (_ANGLE_UNITS if is_angle else _SPEED_UNITS)[unit]
        si_unit = "rad" if is_angle else "rad/s"
        columns.append(_Column(channel, "" if unit == si_unit else unit, sign[channel] * factor * values, "%.10g"))
    return columns


def _sidecar(log: SynthLog, out: LogFormat, columns: list[_Column]) -> dict[str, Any] | None:
    """The loader config the written file needs, or None (plain SI CSV in model convention)."""
    data: dict[str, Any] = {}
    if log.spec.locked:
        data["locked"] = log.spec.locked
    if out.rig_sign_convention:
        data["rig_sign_convention"] = True
    if out.declare_offsets:
        offsets = {ch: float(log.model_values.get(f"{ch}_offset", 0.0)) for ch in _angles(log.spec.locked)}
        flip = {ch: -1.0 if out.rig_sign_convention and ch in SIGN_FLIPPED_CHANNELS else 1.0 for ch in offsets}
        declared = {ch: flip[ch] * v + 0.0 for ch, v in offsets.items() if v != 0.0}
        if declared:
            data["offsets"] = declared
    units = {c.name: c.unit for c in columns if c.unit}
    if units and (out.units_in_sidecar or out.fmt == "mat"):
        data["units"] = units
    if out.fmt == "mat":
        data["column_map"] = {c.name: f"{MAT_VARIABLE}.signals({k}).values"
                              for k, c in enumerate(columns[1:], start=1)}
    if not data:
        return None
    ExperimentConfig.from_dict(data, source="synth sidecar")
    return data


def _csv_bytes(columns: list[_Column], unit_in_header: bool) -> bytes:
    header = ",".join(f"{c.name}[{c.unit}]" if c.unit and unit_in_header else c.name for c in columns)
    buffer = io.StringIO(newline="")
    np.savetxt(buffer, np.column_stack([c.values for c in columns]), fmt=[c.fmt for c in columns],
               delimiter=",", header=header, comments="", newline="\n")
    return buffer.getvalue().encode("ascii")


def _mat_bytes(columns: list[_Column]) -> bytes:
    """A Simulink Structure With Time: ``trms_log.time``, ``trms_log.signals(k).values/label``."""
    signals = np.empty((1, len(columns) - 1), dtype=[("values", "O"), ("dimensions", "O"), ("label", "O")])
    for k, column in enumerate(columns[1:]):
        signals[0, k] = (column.values.reshape(-1, 1), np.array([[1.0]]), column.name)
    record = np.empty((1, 1), dtype=[("time", "O"), ("signals", "O"), ("blockName", "O")])
    record[0, 0] = (columns[0].values.reshape(-1, 1), signals, "trms_synth")
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, {MAT_VARIABLE: record}, format="5", do_compression=True)
    return buffer.getvalue()


def _json_bytes(data: Mapping[str, Any]) -> bytes:
    return (json.dumps(data, indent=2) + "\n").encode("utf-8")


def _beyond_the_rig(log: SynthLog) -> dict[str, Any]:
    """The model values less the rig's own end stops: the effects the spec hides in the log (its
    stops are the rig, unless the spec's own values change them)."""
    own = log.spec.profile.stops()
    return {k: v for k, v in log.model_values.items() if not (k in own and own[k] == v)}


def truth_record(log: SynthLog, out: LogFormat, log_name: str, sidecar_name: str | None,
                 log_bytes: bytes, sidecar_bytes: bytes | None = None) -> dict[str, Any]:
    """Ground truth of a written log: spec, true parameter values, simulator, measurement."""
    spec = log.spec
    m = spec.measurement
    logged = list(log.measured)
    return {
        "generator": "trms.synth",
        "truth_format": TRUTH_FORMAT,
        "log": log_name,
        "log_sha256": hashlib.sha256(log_bytes).hexdigest(),
        "sidecar": sidecar_name,
        **({"sidecar_sha256": hashlib.sha256(sidecar_bytes).hexdigest()} if sidecar_bytes is not None else {}),
        "spec": spec.to_dict(),
        "output": out.to_dict(),
        "simulator": log.simulator,
        "effects": {name: {**effects.CATALOG[name].off_values(), **values} for name, values in spec.effects.items()},
        "structure": {name: {"parameters": STRUCTURES[name].values(values),
                             "representable": STRUCTURES[name].representable}
                      for name, values in spec.structure.items()},
        "model_values": dict(log.model_values),
        "rig": {"name": spec.rig, **spec.profile.facts()},
        "active_effects": list(effects.active(_beyond_the_rig(log))),
        "implausible": effects.implausible(log.model_values),
        "seed": spec.seed,
        "noise": {ch: m.sigma(ch) for ch in logged},
        "quantum_rad": {ch: m.quantum for ch in logged if ch in ("psi", "phi")},
        "n_samples": int(log.time.size),
        "sample_time": spec.dt,
        "u_range": [[float(log.u[:, i].min()), float(log.u[:, i].max())] for i in range(2)],
    }


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() and not path.is_symlink() else None
    except OSError:
        return None


def _previous_truth(true_path: Path) -> dict[str, Any] | None:
    """The truth file of an earlier ``write_log`` at the same path, if that is what is there."""
    try:
        data = json.loads(true_path.read_text(encoding="utf-8")) if true_path.is_file() else None
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("generator") == "trms.synth" else None


def _owned(path: Path, side_path: Path, true_path: Path) -> dict[Path, bool]:
    """Which of the three files a previous run wrote: a log or sidecar is ours when the previous
    truth file holds its hash (so an edited log is no longer ours), the truth file when it says so."""
    truth = _previous_truth(true_path)
    if truth is None:
        return {path: False, side_path: False, true_path: False}
    return {path: truth.get("log") == path.name and truth.get("log_sha256") == _sha256(path),
            side_path: truth.get("sidecar") == side_path.name and truth.get("sidecar_sha256") == _sha256(side_path),
            true_path: True}


def check_targets(path: str | Path, force: bool = False) -> None:
    """Every file ``write_log(path)`` would write or remove is absent, ours, or ``force``;
    OutputError otherwise. Cheap: call it before the work."""
    path = Path(path)
    side_path, true_path = sidecar_path(path), truth_path(path)
    owned = _owned(path, side_path, true_path)
    check_file(path, owned=owned[path], force=force, what="log")
    check_file(true_path, owned=owned[true_path], force=force, what="truth file")
    if os.path.lexists(side_path):
        # replaced by the new sidecar, or (without one) removed: a stale one would be read with the log
        check_file(side_path, owned=owned[side_path], force=force, what="sidecar")


def write_log(log: SynthLog, path: str | Path, out: LogFormat | None = None, force: bool = False) -> WrittenLog:
    """Write the log, its loader sidecar (if needed) and the truth file; returns their paths.

    ``out`` defaults to SI units in the model's convention, as CSV or, for a ``.mat`` path, MAT.
    An existing file is replaced only if an earlier ``write_log`` wrote it (its hash is in the
    truth file beside it), or with ``force`` (:func:`trms.outputs.check_file`).
    """
    path = Path(path)
    is_mat = path.suffix.lower() == ".mat"
    out = out or LogFormat(fmt="mat" if is_mat else "csv")
    if is_mat != (out.fmt == "mat"):
        raise SynthError(f"{path.name}: a {out.fmt} log needs the suffix {'.mat' if out.fmt == 'mat' else '.csv'}")
    if not path.parent.is_dir():
        raise SynthError(f"{path.parent} is not a folder: create it first")
    columns = _columns(log, out)
    sidecar = _sidecar(log, out, columns)
    side_path, true_path = sidecar_path(path), truth_path(path)
    check_targets(path, force)
    data = _mat_bytes(columns) if out.fmt == "mat" else _csv_bytes(columns, not out.units_in_sidecar)
    side_bytes = _json_bytes(sidecar) if sidecar is not None else None
    atomic_write(path, data)
    if side_bytes is not None:
        atomic_write(side_path, side_bytes)
    elif os.path.lexists(side_path):
        side_path.unlink()  # checked above: ours, or --force
        logger.info("removed the stale sidecar %s", side_path)
    other = find_sidecar(path) if side_bytes is None else None
    if other is not None:
        logger.warning("%s will be read as the sidecar of %s: remove it", other, path)
    side_name = side_path.name if sidecar is not None else None
    atomic_write(true_path, _json_bytes(truth_record(log, out, path.name, side_name, data, side_bytes)))
    logger.info("wrote %s (%d samples), truth %s", path, log.time.size, true_path)
    return WrittenLog(path, true_path, side_path if sidecar is not None else None)


#: 60 s at 100 Hz, PRBS on both rotors, 4096-count encoders, small noise, and an effect the demo's
#: user did not declare: aerodynamic drag on pitch. A PRBS swings the beam at up to 2 rad/s, where
#: the drag torque c_dpsi*psi_dot^2 is 4e-3 N m, and over a range of speeds on which a quadratic
#: law and a re-tuned viscous and Coulomb friction differ well above the encoder step.
DEMO_SPEC = SynthSpec(
    duration=60.0,
    sample_rate=100.0,
    excitation="prbs",
    seed=2024,
    effects={"pitch_quadratic_drag": {"c_dpsi": 1.0e-3}},
    measurement=Measurement(cpr=4096, sigma_psi=2e-4, sigma_phi=2e-4),
)
DEMO_FORMAT = LogFormat()
DEMO_NAME = "demo_log.csv"


def default_log_path() -> Path:
    """The bundled demo log (``python/trms/data/demo_log.csv``; its truth file is next to it)."""
    return Path(__file__).resolve().parents[1] / DEMO_NAME


def write_demo_log(directory: str | Path, force: bool = False) -> WrittenLog:
    """(Re)generate the demo log deterministically into ``directory`` (in a checkout,
    ``python/trms/data`` regenerates the bundled copy)."""
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    return write_log(synthesize(DEMO_SPEC), folder / DEMO_NAME, DEMO_FORMAT, force=force)
