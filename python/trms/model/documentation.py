"""The FMU's ``documentation/index.html``, generated from the sources the code is generated from.

The variable table comes from ``modelDescription.xml`` (the one source of names, units, start
values, ranges and descriptions), the interfaces and the model structure from the same file, and
the effect catalog from the effect registry (:mod:`trms.model.effects`), each effect with the
descriptions of its parameters, which give its equation. Every cell and heading that holds data
is escaped by :func:`trms.markup.html_text`: an augmented FMU's provenances name a file path.
"""

from __future__ import annotations

from pathlib import Path

from trms.markup import html_text
from trms.model.codegen import range_text
from trms.model.description import MODEL_DESCRIPTION, Variable, variables
from trms.model.effects import EFFECTS

PAPER = "Complete dynamic model of the Twin Rotor MIMO System (TRMS) with experimental validation"
INDEX = "documentation/index.html"

_COLUMNS = ("name", "vr", "causality", "type", "unit", "display unit", "start", "range", "description",
            "provenance")


def _row(cells: list[str], tag: str = "td") -> str:
    return "<tr>" + "".join(f"<{tag}>{html_text(c)}</{tag}>" for c in cells) + "</tr>"


def _variable_table(vs: tuple[Variable, ...]) -> str:
    rows = [_row(list(_COLUMNS), "th")]
    for v in vs:
        rows.append(_row([v.name, str(v.value_reference), v.causality, v.type, v.unit or "", v.display_unit or "",
                          "" if v.start is None else str(v.start), range_text(v), v.description,
                          v.provenance or ""]))
    return "<table border=\"1\">\n" + "\n".join(rows) + "\n</table>\n"


def _effect_table(vs: tuple[Variable, ...]) -> str:
    """One row per effect of the registry: what it is, and each parameter with its off value and
    its description from the XML (which states the term it adds)."""
    by_name = {v.name: v for v in vs}
    rows = [_row(["effect", "what it models", "parameter", "off", "term (modelDescription.xml)"], "th")]
    for effect in EFFECTS:
        for k, q in enumerate(effect.parameters):
            head = [effect.name, effect.description] if k == 0 else ["", ""]
            rows.append(_row([*head, q.name, str(q.off), by_name[q.name].description]))
    return "<table border=\"1\">\n" + "\n".join(rows) + "\n</table>\n"


_EQUATIONS = """
<h2>Equations</h2>
<p>State x = (psi, phi, psi_dot, phi_dot, omega_m, omega_t); inputs u_m, u_t clipped to [-u_max, u_max].</p>
<pre>
(3)   i = (k_u*u - k_v*omega)/R                                   (motor inductance neglected)
(30)  I_m1*omega_m' = k_tm*i_m - f_vm*omega_m - C_Qm*omega_m*|omega_m|
(31)  I_t1*omega_t' = k_tt*i_t - f_vt*omega_t - C_Qt*omega_t*|omega_t|
(26)  I_psi*psi'' = -I_t1*omega_t' + H_c*phi''*cos(psi) + H_s*phi''*sin(psi)
                    + G_c*sin(psi) - G_s*cos(psi) - 1/2*I_c*phi_dot^2*sin(2 psi)
                    - I_m1*phi_dot*omega_m*sin(psi) + C_Tm*omega_m*|omega_m|*l_m
                    - C_Rt*omega_t*|omega_t| - f_vpsi*psi_dot - f_cpsi*sgn(psi_dot)
(27)  (I_phi + I_c*cos^2 psi)*phi'' = -I_m1*omega_m'*cos(psi) + H_c*psi''*cos(psi) + H_s*psi''*sin(psi)
                    + H_s*psi_dot^2*cos(psi) - H_c*psi_dot^2*sin(psi) + I_c*sin(2 psi)*phi_dot*psi_dot
                    + I_m1*omega_m*psi_dot*sin(psi) + C_Tt*omega_t*|omega_t|*l_t*cos(psi)
                    - C_Rm*omega_m*|omega_m|*cos(psi) - f_vphi*phi_dot - f_cphi*sgn(phi_dot) - C_c*(phi - phi_0)
</pre>
<p>C_Tm, C_Rm, C_Qm and C_Tt take their _pos value for a non-negative rotor speed and their _neg value
otherwise. sgn(q_dot) is evaluated as tanh(q_dot/v_c). With full_rotor_dynamics = true, eqs. (28)-(29)
replace (30)-(31). Eqs. (26)-(27) are solved together as a 2x2 linear system in psi'' and phi''.</p>
<h2>Sign convention</h2>
<ul>
<li>psi: pitch angle, positive nose up (main rotor end of the beam up), 0 with the beam horizontal; at
rest without thrust the beam hangs at psi_eq = atan2(-G_s, -G_c), about -0.51 rad.</li>
<li>phi: yaw angle in the model's sense, the sense in which the tail rotor's positive thrust turns the
beam (C_Tt*omega_t*|omega_t|*l_t*cos(psi) in eq. (27)); the cable pulls it back to phi_0.</li>
<li>u_m, u_t: a positive command gives the motor voltage k_u*u, which with the default gains k_um, k_ut
drives the rotor at positive speed; a positive main rotor speed lifts the nose (thrust C_Tm_pos).</li>
<li>Rates and rotor speeds are derivatives of these angles: psi_dot = d(psi)/dt, omega_m = d(rho_m)/dt.</li>
<li>The outputs psi and phi carry the sensor offsets psi_offset, phi_offset (effect sensor_offset, 0 by
default); the equations use the angles without them.</li>
</ul>
"""

_INTERFACES = """
<h2>Interfaces</h2>
<p>One FMU, both FMI 2.0 interfaces, model identifier trms:</p>
<ul>
<li>Co-Simulation: fmi2DoStep integrates with an embedded adaptive Dormand-Prince 5(4) solver (rel_tol,
abs_tol; the master's tolerance becomes rel_tol unless rel_tol is set) and lands on every communication
point. Inputs are held over a step. All effects, including the input delay T_d.</li>
<li>Model Exchange: six continuous states (psi, phi, psi_dot, phi_dot, omega_m, omega_t, the angles with
their sensor offsets), their derivatives psi_dot, phi_dot, psi_ddot, phi_ddot, omega_m_dot, omega_t_dot, no
event indicators (the right-hand side is once differentiable in the states). The input delay T_d &gt; 0
cannot be expressed in Model Exchange and is refused by fmi2ExitInitializationMode.</li>
</ul>
<p>Direct feedthrough: only the motor currents i_m, i_t depend on the inputs without delay (eq. (3));
psi, phi and the rates do not, so closing a loop from psi or phi to u_m, u_t makes no algebraic loop
(the dependencies of &lt;ModelStructure&gt;).</p>
<p>Log categories: logStatusError, logStatusWarning and logStatusDiscard are always logged; logEvents with
loggingOn or fmi2SetDebugLogging; logSolver, one line per communication step, only when named in
fmi2SetDebugLogging.</p>
"""

_USAGE = """
<h2>Usage</h2>
<p>With fmpy (Python):</p>
<pre>
import numpy as np
from fmpy import simulate_fmu

t = np.arange(0.0, 20.0 + 1e-9, 0.01)
u = np.zeros(t.size, dtype=[("time", float), ("u_m", float), ("u_t", float)])
u["time"] = t
u["u_m"] = 1.2                                   # main rotor command: lifts the beam near horizontal
result = simulate_fmu("trms.fmu", stop_time=20.0, output_interval=0.01, input=u,
                      output=["psi", "phi", "omega_m"], fmi_type="CoSimulation")   # or "ModelExchange"
print(result["psi"][-1])                         # pitch angle [rad] after 20 s
</pre>
<p>From a shell: fmpy simulate trms.fmu --show-plot (the default experiment: the beam falls from horizontal
to its rest angle in 120 s).</p>
"""


def render(vs: tuple[Variable, ...]) -> str:
    """The whole page for the variables ``vs`` (the base XML's, or an augmented one's)."""
    return (
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>trms FMU</title></head><body>\n"
        "<h1>trms: Twin Rotor MIMO System</h1>\n"
        "<p>FMI 2.0 Model Exchange and Co-Simulation FMU of the Euler-Lagrange TRMS model, eqs. (3), (26)-(31),"
        f" with the parameters of Tables 1 and 2 of the paper <cite>{html_text(PAPER)}</cite>.</p>\n"
        + _INTERFACES + _USAGE + _EQUATIONS
        + "<h2>Effect catalog (all off by default)</h2>\n" + _effect_table(vs)
        + "<h2>Variables</h2>\n" + _variable_table(vs) + "</body></html>\n"
    )


def members(model_description: Path = MODEL_DESCRIPTION) -> dict[str, str]:
    """The documentation entries of the FMU of this modelDescription.xml."""
    return {INDEX: render(variables(model_description))}
