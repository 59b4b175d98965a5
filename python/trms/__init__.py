"""trms: reference model of the Twin Rotor MIMO System (TRMS).

The public API (the command line, :mod:`trms.cli`, is a thin layer over it):

- :func:`load_log`: read a rig log (CSV or MATLAB .mat) into a :class:`~trms.data.logs.Log`;
- :func:`simulate`: run the model (the FMU's own C core) on a grid with held inputs;
- :func:`diagnose`: replay a log, find the missing effect, refit; writes a report only if asked;
- :func:`build_fmu`: build and validate ``trms.fmu`` with CMake and gcc;
- :func:`synth`: a synthetic rig log with known truth.

Every error trms raises on purpose derives from :class:`TrmsError`. Submodules are imported on
first use, so ``import trms`` stays cheap.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trms.errors import TrmsError

if TYPE_CHECKING:
    import numpy as np

    from trms.data.logs import Log
    from trms.data.synth import SynthLog
    from trms.pipeline.diagnose import DiagnoseResult

__version__ = "0.1.0"
__all__ = ["TrmsError", "__version__", "build_fmu", "diagnose", "load_log", "simulate", "synth"]


def load_log(path: str | Path, config: Mapping[str, Any] | None = None, sidecar: str | Path | None = None) -> Log:
    """Read a rig log.

    Parameters
    ----------
    path : str or Path
        A CSV (header ``time,u_m,u_t,psi,phi`` and optionally ``omega_m,omega_t``, units in
        brackets) or a MATLAB .mat file.
    config : mapping, optional
        The experiment configuration (the sidecar's keys: locked axes, units, offsets, column map).
    sidecar : str or Path, optional
        A JSON sidecar; by default ``LOG.json`` beside the log is used if present.

    Returns
    -------
    Log
        Time, channels in SI units and the model's sign convention, notes and configuration.

    Raises
    ------
    trms.data.logs.LogError
        One line naming the file, the row and what is wrong.
    """
    from trms.data.logs import load_log as _load

    return _load(path, config=config, sidecar=sidecar)


def simulate(t: np.ndarray, u: np.ndarray, parameters: Mapping[str, float | int | bool] | None = None
             ) -> dict[str, np.ndarray]:
    """Simulate the model as an FMI master steps the FMU: ``u[k]`` held on ``[t[k], t[k+1])``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Strictly increasing communication points [s].
    u : ndarray, shape (n, 2)
        The inputs ``u_m``, ``u_t`` [V].
    parameters : mapping, optional
        Start values of any FMU parameters (names as in ``modelDescription.xml``).

    Returns
    -------
    dict of ndarray
        ``time`` and every output (psi, phi, psi_dot, phi_dot, omega_m, omega_t, i_m, i_t).
    """
    from trms.model.description import OUTPUT_NAMES
    from trms.runtime import core

    result = core.simulate(t, u, parameters)
    return {"time": result.t, **{name: result.y[:, k] for k, name in enumerate(OUTPUT_NAMES)}}


def diagnose(log: str | Path | Log, out: str | Path | None = None, *, force: bool = False,
             **options: Any) -> DiagnoseResult:
    """Replay a log, find the effect the model lacks, refit, and say how much it explains.

    Parameters
    ----------
    log : str, Path or Log
        A log file (loaded with :func:`load_log`) or an already loaded log.
    out : str or Path, optional
        The report folder (report.json, report.md, plots, the augmented FMU). Without it,
        nothing is written.
    force : bool
        Replace an existing ``out`` that trms did not write (never an input; docs/safety.md).
    **options
        ``fit_fraction`` (default 0.6), ``max_effects`` (3), ``progress`` (a callable taking
        :class:`trms.progress.ProgressEvent`); the nominal model: ``rig`` (a profile of
        :data:`trms.model.rigs.RIGS`, default ``"trms"``), ``params_file`` (a JSON parameter file)
        and ``parameters`` (a mapping of modelDescription.xml parameters, over both; every value's
        source goes into the report); for a file, also ``config`` and ``sidecar``.

    Returns
    -------
    DiagnoseResult
        ``verdict``, ``effects``, ``metrics``, ``parameters`` (of the augmented model), ``summary``.
    """
    from trms.data.logs import Log as _Log
    from trms.pipeline import diagnose as _pipeline

    target = None if out is None else Path(out)
    if isinstance(log, _Log):
        return _pipeline.run(log, target, force=force, **options)
    return _pipeline.diagnose(Path(log), target, force=force, **options)


def build_fmu(build_dir: str | Path | None = None) -> Path:
    """Build and validate ``trms.fmu`` (and the core library) with CMake and gcc.

    Parameters
    ----------
    build_dir : str or Path, optional
        Defaults to ``build/`` in a checkout and to the per-user cache folder otherwise
        (``TRMS_BUILD_DIR`` overrides both).

    Returns
    -------
    Path
        The FMU.
    """
    from trms.runtime import builder

    return builder.build(Path(build_dir) if build_dir is not None else builder.BUILD_DIR).fmu


def synth(spec: Mapping[str, Any] | None = None, out: str | Path | None = None, *, force: bool = False) -> SynthLog:
    """A synthetic rig log from the model, with known truth.

    Parameters
    ----------
    spec : mapping, optional
        :class:`trms.data.synth.SynthSpec` fields (duration, sample_rate, excitation, seed,
        effects, structure, measurement, ``rig`` and ``parameters``: the rig profile and the
        parameters over it, ...); defaults to 60 s of multisine at 100 Hz on the paper's rig,
        within its end stops.
    out : str or Path, optional
        Write the log (.csv or .mat), its sidecar if needed and its truth file there.
    force : bool
        Replace existing files that an earlier ``synth`` did not write.

    Returns
    -------
    SynthLog
        Time, inputs, true states, measured channels and the model values used.
    """
    from trms.data import synth as _synth

    log = _synth.synthesize(_synth.SynthSpec.from_dict(dict(spec or {})))
    if out is not None:
        _synth.write_log(log, Path(out), force=force)
    return log
