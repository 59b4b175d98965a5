"""Synthetic rig logs from the model: test data for the measured-data loop and the demo log.

``python -m trms synth OUT.csv`` simulates the model on a log's sample grid, with effects of the
catalog (:mod:`trms.model.effects`) and structure outside it switched on, passes the result through a
measurement model and writes a log that :func:`trms.data.logs.load_log` reads, next to a ground-truth
JSON file (``OUT.truth.json``) that says what was simulated. The diagnosis never reads the truth
file; tests compare its findings with it.

Pipeline (:func:`synthesize`):

1. **Excitation** (:func:`excitation`) on the grid ``t_k = k/sample_rate``: the paper's four
   open-loop tests (``square_pitch``, ``square_yaw``, ``sines``, ``squares``, from
   :mod:`trms.model.scenarios`), a random-phase ``multisine``, a ``prbs`` on both inputs (maximum-length
   LFSR sequences, seeded, clocked every ``prbs_clock`` seconds between two levels within
   +-u_max) or ``free_decay`` (rotors off). ``amplitude`` scales each input about its mid level,
   so an excitation can be driven beyond the rig's range +-2.5 V (the model clips at ``u_max``,
   the catalog's ``input_saturation`` clips tighter): the log records the *commanded* value, as
   a rig's DAQ does. The commanded input is rounded to the log's 1 uV resolution before it is
   simulated, so that replaying the logged input reproduces the run.
2. **Simulation** with ``u_k`` held on ``[t_k, t_k+1)``, as the FMU under an FMI master:
   :func:`trms.runtime.core.simulate` (the FMU's C core) whenever the spec can be expressed by model
   parameters, else :func:`simulate_reference`, the NumPy reference integrated by ``solve_ivp``
   sample interval by sample interval with the extra torque of the structure added.
3. **Measurement** (:func:`measure`): encoder backlash (if any), additive white Gaussian noise,
   then quantisation of the angles to ``2*pi/cpr``; tacho noise on the rotor speeds.

Structure outside the catalog (:data:`STRUCTURES`), and whether the catalog can represent it:

``periodic_disturbance`` (A, f, phase)
    A pitch torque ``A*sin(2*pi*f*t + phase)`` (a nearby fan, a vibrating table). Not
    representable: every catalog and generic term is a function of the state and input, this one
    of time. Simulated with the NumPy reference.
``pitch_spring`` (k, psi_rest)
    A linear torsion spring on pitch, ``-k*(psi - psi_rest)`` (a cable or return spring).
    Representable for ``psi_rest = 0``: it *is* the generic term ``g_psi_psi = -k``, simulated by
    the C core. With ``psi_rest != 0`` the constant torque ``k*psi_rest`` has no basis function in
    the generic library (only psi, sin psi, cos psi, ...), so it is simulated with the reference.
``input_backlash`` (b_m, b_t)
    Hysteresis between command and drive: a play (backlash) operator of half-width ``b`` on each
    motor command; after a reversal the drive holds until the command has moved by ``2b``. Not
    representable: the catalog's input maps (dead zone, saturation) are memoryless. Exact in the C
    core: the commands are held per sample, so the play of the held command is the held play.
``encoder_backlash`` (b_psi, b_phi)
    Play of half-width ``b`` in the coupling between a pivot shaft and its encoder. Not
    representable by any model term: it acts on the sensor, not on the dynamics. Applied to the
    sampled angles, which is exact while the angle is monotone between two samples.

The catalog's ``sensor_offset`` is the encoder zero offset: the model outputs ``psi + psi_offset``
and the log shows that reading; :class:`LogFormat` ``declare_offsets`` writes the offsets into the
sidecar (``ExperimentConfig.offsets``) as a user who knows them would.

Files (:func:`write_log`): a CSV log (header ``time,u_m,u_t,psi,phi`` plus ``omega_m,omega_t``
with a tacho, units in brackets when not SI) or a MATLAB ``.mat`` file holding a Simulink
Structure With Time; a loader sidecar ``OUT.csv.json`` when the loader needs one (rig sign
convention, declared offsets, a locked axis, units not in the header, every ``.mat``); the truth
file. Each is written to a temporary file in the target folder and renamed into place.

The modules: :mod:`~trms.data.synth.spec` (the spec, its validation, the structure outside the
catalog), :mod:`~trms.data.synth.excitation`, :mod:`~trms.data.synth.simulate`,
:mod:`~trms.data.synth.measure` (the measurement model and :func:`synthesize`) and
:mod:`~trms.data.synth.write` (the files, and the bundled demo log).
"""

from __future__ import annotations

from trms.data.synth.excitation import PRBS_TAPS, excitation, input_grid, play, prbs_bits, read_commands
from trms.data.synth.measure import SynthLog, measure, synthesize
from trms.data.synth.simulate import PitchTorque, model_values, simulate_reference
from trms.data.synth.spec import (
    EXCITATIONS,
    LOCKED,
    MAX_AMPLITUDE,
    MAX_DURATION,
    MIN_CPR,
    MIN_SAMPLES,
    SAMPLE_RATE_RANGE,
    STRUCTURES,
    U_DECIMALS,
    U_MAX,
    Measurement,
    Structure,
    SynthError,
    SynthSpec,
)
from trms.data.synth.write import (
    DEMO_FORMAT,
    DEMO_NAME,
    DEMO_SPEC,
    FORMATS,
    MAT_VARIABLE,
    TRUTH_FORMAT,
    LogFormat,
    WrittenLog,
    check_targets,
    default_log_path,
    sidecar_path,
    truth_path,
    truth_record,
    write_demo_log,
    write_log,
)

__all__ = [
    "DEMO_FORMAT",
    "DEMO_NAME",
    "DEMO_SPEC",
    "EXCITATIONS",
    "FORMATS",
    "LOCKED",
    "MAT_VARIABLE",
    "MAX_AMPLITUDE",
    "MAX_DURATION",
    "MIN_CPR",
    "MIN_SAMPLES",
    "PRBS_TAPS",
    "SAMPLE_RATE_RANGE",
    "STRUCTURES",
    "TRUTH_FORMAT",
    "U_DECIMALS",
    "U_MAX",
    "LogFormat",
    "Measurement",
    "PitchTorque",
    "Structure",
    "SynthError",
    "SynthLog",
    "SynthSpec",
    "WrittenLog",
    "check_targets",
    "default_log_path",
    "excitation",
    "input_grid",
    "measure",
    "model_values",
    "play",
    "prbs_bits",
    "read_commands",
    "sidecar_path",
    "simulate_reference",
    "synthesize",
    "truth_path",
    "truth_record",
    "write_demo_log",
    "write_log",
]
