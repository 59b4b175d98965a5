"""The model's structure: which knowns each output and each state derivative depends on.

``<ModelStructure>`` of ``modelDescription.xml`` is generated from this declaration by
:mod:`trms.model.codegen` (``python -m trms codegen``), so the XML's variables stay the one source
of names and this module the one source of dependencies. The knowns are the inputs and the
continuous states (FMI 2.0 section 3.2.2: an output or a derivative depends on them). Each entry
cites the equation that makes the dependency; ``tests/test_model_structure.py`` probes the FMU
numerically (every input and state perturbed, in Model Exchange and in Co-Simulation) and asks that
what it observes, over the default parameters and the effects switched on, is exactly what is
declared here.

The dependencies hold for every parameter value: a parameter such as ``full_rotor_dynamics`` that
adds a coupling adds it to the declaration. ``dependenciesKind`` (FMI 2.0 section 2.2.8):
``constant`` when the unknown is the known plus a fixed offset or a copy of it, ``fixed`` when
it is linear in the known with a coefficient of fixed parameters only, ``dependent`` otherwise.
"""

from __future__ import annotations

from typing import Literal

from trms.model.description import INPUT_NAMES, STATE_NAMES, ModelDescriptionError, Variable

Kind = Literal["constant", "fixed", "dependent"]
Dependencies = tuple[tuple[str, Kind], ...]

#: Every known, dependent: eqs. (26)-(27) couple pitch and yaw through the mass matrix, and with
#: full_rotor_dynamics (28)-(29) the rotor accelerations take in both beam accelerations.
_EVERYTHING: Dependencies = tuple((name, "dependent") for name in (*INPUT_NAMES, *STATE_NAMES))

#: The outputs in value-reference order, each with its knowns.
OUTPUTS: dict[str, Dependencies] = {
    "psi": (("psi", "constant"),),  # the state plus the fixed sensor offset psi_offset (sensor_offset)
    "phi": (("phi", "constant"),),  # the state plus phi_offset
    "psi_dot": (("psi_dot", "constant"),),
    "phi_dot": (("phi_dot", "constant"),),
    "omega_m": (("omega_m", "constant"),),
    "omega_t": (("omega_t", "constant"),),
    # eq. (3): i = (k_u*u_d - k_v*omega)/R with u_d the clipped, dead-zoned, saturated command:
    # direct feedthrough of the input, nonlinear in it, linear in the rotor speed
    "i_m": (("u_m", "dependent"), ("omega_m", "fixed")),
    "i_t": (("u_t", "dependent"), ("omega_t", "fixed")),
}

#: The state derivatives in the order of the state vector (STATE_NAMES), keyed by the variable
#: that holds the derivative, with its knowns.
DERIVATIVES: dict[str, Dependencies] = {
    "psi_dot": (("psi_dot", "constant"),),  # d(psi)/dt = psi_dot
    "phi_dot": (("phi_dot", "constant"),),  # d(phi)/dt = phi_dot
    "psi_ddot": _EVERYTHING,     # eqs. (26)-(27) solved together
    "phi_ddot": _EVERYTHING,
    "omega_m_dot": _EVERYTHING,  # eq. (30): u_m, omega_m; (28): every known through phi''
    "omega_t_dot": _EVERYTHING,  # eq. (31): u_t, omega_t; (29): every known through psi''
}


def _index(name: str, vs: tuple[Variable, ...]) -> int:
    for k, v in enumerate(vs, start=1):
        if v.name == name:
            return k
    raise ModelDescriptionError(f"the model structure names {name!r}, which modelDescription.xml does not declare")


def _check(vs: tuple[Variable, ...]) -> None:
    """The declaration covers exactly the XML's outputs, and the derivatives follow the states."""
    outputs = [v.name for v in vs if v.causality == "output"]
    if list(OUTPUTS) != outputs:
        raise ModelDescriptionError(f"structure.OUTPUTS {list(OUTPUTS)} differ from the XML's outputs {outputs}")
    by_name = {v.name: v for v in vs}
    for state, derivative in zip(STATE_NAMES, DERIVATIVES, strict=True):
        v = by_name.get(derivative)
        if v is None or v.derivative is None or vs[v.derivative - 1].name != state:
            raise ModelDescriptionError(f"{derivative!r} is not declared derivative=\"{_index(state, vs)}\" of {state!r}")


def _unknown(name: str, deps: Dependencies | None, vs: tuple[Variable, ...]) -> str:
    """One <Unknown>; ``deps`` None leaves the dependencies out (FMI 2.0: on every known)."""
    attrs = f'index="{_index(name, vs)}"'
    if deps is not None:
        ordered = sorted((_index(known, vs), kind) for known, kind in deps)
        attrs += f' dependencies="{" ".join(str(k) for k, _ in ordered)}"'
        attrs += f' dependenciesKind="{" ".join(kind for _, kind in ordered)}"'
    return f"      <Unknown {attrs}/>"


def render_model_structure(vs: tuple[Variable, ...]) -> str:
    """The <ModelStructure> element: Outputs and Derivatives with their dependencies, and the
    InitialUnknowns (the outputs and the derivatives, all computed from the start values; their
    dependencies are left out: they depend on the start parameters of every state)."""
    _check(vs)
    initial = sorted({*OUTPUTS, *DERIVATIVES}, key=lambda name: _index(name, vs))
    lines = ["  <ModelStructure>", "    <Outputs>"]
    lines += [_unknown(name, deps, vs) for name, deps in OUTPUTS.items()]
    lines += ["    </Outputs>", "    <Derivatives>"]
    lines += [_unknown(name, deps, vs) for name, deps in DERIVATIVES.items()]
    lines += ["    </Derivatives>", "    <InitialUnknowns>"]
    lines += [_unknown(name, None, vs) for name in initial]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>"]
    return "\n".join(lines)
