"""The shared Inteco TRAS logs: ready configurations (:func:`tras_presets`) and static thrust files."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from trms.data.logs import files
from trms.data.logs.channels import TIME
from trms.data.logs.config import ExperimentConfig
from trms.data.logs.errors import LogDataError, LogFormatError
from trms.data.logs.files import _as_path, _open_regular, _read_head
from trms.data.logs.mat import _as_vector, _describe_mat, _loadmat, _shape


@dataclass(frozen=True)
class StaticThrust:
    """Static thrust measurement: rotor speed against balance reading (not a time series).

    ``force`` is the raw balance reading, offset not removed: calibrating it is part of the fit.
    """

    omega: np.ndarray
    force: np.ndarray
    source: str
    notes: tuple[str, ...] = ()


def load_static_thrust(path: str | bytes | os.PathLike[str], *, rpm_column: int = 1) -> StaticThrust:
    """Read a static thrust .mat file (variables ``rpm`` N x 2 and ``force`` N x 1).

    ``rpm_column`` (0-based) selects this rotor's speed; in the shared TRAS files column 1
    (MATLAB column 2) is the tested rotor and column 0 the other one (about zero).
    """
    path = _as_path(path)
    limit = files.DEFAULT_MAX_FILE_BYTES  # read now: assigning the package's constant changes it
    with _open_regular(path, limit, "DEFAULT_MAX_FILE_BYTES") as fh:
        variables = _loadmat(path, fh, _read_head(path, fh))
    for name in ("rpm", "force"):
        if name not in variables:
            raise LogFormatError(
                f"variable {name!r} missing for a static thrust file; file contains: "
                f"{_describe_mat(variables)}",
                path=path,
                column=name,
            )
    rpm_matrix = np.asarray(variables["rpm"])
    if rpm_matrix.ndim != 2 or not 0 <= rpm_column < rpm_matrix.shape[1]:
        raise LogFormatError(
            f"rpm is {_shape(rpm_matrix)}: no column {rpm_column + 1} (1-based)", path=path,
            column="rpm",
        )
    rpm = _as_vector(path, rpm_matrix[:, rpm_column], f"rpm(:,{rpm_column + 1})")
    force = _as_vector(path, variables["force"], "force")
    if rpm.size != force.size:
        raise LogFormatError(f"rpm has {rpm.size} rows but force has {force.size}", path=path)
    for name, values in (("rpm", rpm), ("force", force)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise LogDataError(f"non-finite value in {name} at row {bad[0] + 1}", path=path,
                               column=name, row=int(bad[0]) + 1)
    notes = (f"omega <- rpm(:,{rpm_column + 1}) converted rpm -> rad/s",
             "force is the raw balance reading (offset not removed)")
    return StaticThrust(omega=rpm * (math.pi / 30.0), force=force, source=str(path), notes=notes)


def tras_presets() -> dict[str, ExperimentConfig]:
    """Ready configs for the shared Inteco TRAS logs (``shared/data/tras``), keyed by file name.

    The TRAS sign convention relative to the model is not documented, so
    ``rig_sign_convention`` is False; angles are in the encoder frame (zero at power-up, no
    offset applied).  Fresh objects are returned on every call, so callers may modify them.
    """
    return {
        "pitch_free_response.mat": ExperimentConfig(
            locked="yaw",
            rotors_off=True,
            column_map={
                TIME: "SD1.time",
                "psi": "SD1.signals(2).values",
                "phi": "SD1.signals(1).values",
            },
            units={"psi": "deg", "phi": "deg"},
        ),
        "main_rotor_step.mat": ExperimentConfig(
            locked="both",
            column_map={"u_m": "Pitch_char(:,1)", "omega_m": "Pitch_char(:,2)"},
            units={"u_m": "pwm", "omega_m": "tacho_tras"},
            sample_time=0.001,
            defaults={"u_t": 0.0},
        ),
        "tail_rotor_step.mat": ExperimentConfig(
            locked="both",
            column_map={"u_t": "Azimuth_char(:,1)", "omega_t": "Azimuth_char(:,2)"},
            units={"u_t": "pwm", "omega_t": "tacho_tras"},
            sample_time=0.001,
            defaults={"u_m": 0.0},
        ),
    }
