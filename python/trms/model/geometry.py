"""Lumped TRMS model parameters derived from the geometry of Table 1.

The Lagrangian (21a) of the paper groups the geometry into nine constants, eqs. (21b)-(21h):
``I_m1, I_t1, I_psi, I_phi, I_c, G_c, G_s, H_c, H_s``; section 3.4, eqs. (33)-(44), gives each
part's inertia, mass and centre of mass from the simple-body assumptions (thin rods, thin open
cylindrical shells, point counterweight). The steady pitch ``psi_eq`` follows from the static
balance (45).

The printed equations evaluated with the printed Table 1 do *not* give the printed Table 2
"est. value" column. Two reasons were identified (see :func:`_as_computed_by_authors` and
:func:`from_geometry`); ``as_published=True`` (the default) reproduces what the authors
computed, ``as_published=False`` evaluates the equations exactly as printed.
"""

import math
from collections.abc import Mapping

#: Gravity [m s^-2]. Table 2 was computed with 9.81, not 9.8: G_s = M_a g y_Ga gives 0.15360
#: with 9.81 (printed 0.1536) but 0.15344 with 9.8; G_c gives -0.19540 vs -0.19520 (printed
#: -0.1954) and the section-3.5 tuned G_c -0.27504 vs -0.27476 (printed -0.2750).
G = 9.81

#: Table 1 of the paper (TRMS User's Manual values), SI units.
TABLE1: dict[str, float] = {
    "l_t": 0.282,  # tail beam length [m]
    "l_m": 0.246,  # main beam length [m]
    "l_b": 0.290,  # counterbalance beam length [m]
    "l_cb": 0.276,  # distance of the counterweight from the pivot O_b [m]
    "r_ms": 0.155,  # main shield radius [m]
    "r_ts": 0.100,  # tail shield radius [m]
    "r_mr": 0.145,  # main rotor (propeller) radius [m]
    "r_tr": 0.090,  # tail rotor (propeller) radius [m]
    "h": 0.06,  # pivoted beam length, distance O_b-O [m]
    "M_t": 0.221,  # tail rotor mass [kg]
    "M_m": 0.236,  # main rotor mass [kg]
    "m_cb": 0.068,  # counterweight mass [kg]
    "m_t": 0.015,  # tail beam mass [kg]
    "m_m": 0.014,  # main beam mass [kg]
    "m_b": 0.022,  # counterbalance beam mass [kg]
    "m_ts": 0.119,  # tail shield mass [kg]
    "m_ms": 0.219,  # main shield mass [kg]
    "m_h": 0.01,  # pivoted beam mass [kg]
}

#: Table 2 "est. value" column for the geometric parameters; ``psi_eq`` is Table 2's psi_0.
TABLE2_ESTIMATED: dict[str, float] = {
    "I_m1": 4.13e-4,
    "I_t1": 1.49e-4,
    "I_psi": 0.0651,
    "I_phi": 0.0113,
    "I_c": 0.0537,
    "G_c": -0.1954,
    "G_s": 0.1536,
    "H_c": -0.0012,
    "H_s": 0.0012,
    "psi_eq": -0.6663,
}

#: Table 2 "tuned value" entries used here: the rotor spin inertias identified in section 3.5
#: and the measured steady pitch psi_0 of the real plant.
TABLE2_TUNED: dict[str, float] = {
    "I_m1": 1.72e-4,
    "I_t1": 3.24e-5,
    "psi_eq": -0.5093,
}


def _as_computed_by_authors(table1: Mapping[str, float]) -> dict[str, float]:
    """Return ``table1`` with the counterweight arm ``l_cb`` replaced by the main beam ``l_m``.

    Why: every Table 2 value that depends on ``l_cb`` is reproduced only with l_cb = 0.246 m
    (= l_m), not with Table 1's 0.276 m, so the authors evidently evaluated ``l_m`` where
    eqs. (35), (36), (42), (44) print ``l_cb``:

    - G_c = g (-l_b m_b / 2 - l_cb m_cb), eqs. (21b)+(44): -0.2154 Nm as printed; -0.1954 Nm
      (Table 2) requires l_cb = 0.2460 +- 0.0001 m.
    - H_c = h (-l_b m_b / 2 - l_cb m_cb), eqs. (21d)+(42): -0.00132 as printed; -0.00120 with l_m.
    - I_phi, eq. (21f) via I_b22 (36): 0.01237 as printed; 0.01130 with l_m (Table 2: 0.0113).
    - psi_0 = atan2(-G_s, -G_c): -0.6194 as printed; -0.6662 with l_m (Table 2: -0.6663).
    """
    return {**table1, "l_cb": table1["l_m"]}


def rotor_spin_inertia(mass: float, radius: float) -> float:
    """Rotor inertia about its spin axis, I_m1 / I_t1 of eqs. (33), (34): M r^2 / 12.

    Why this form: the text models the propeller as "a thin rod of length 2 r_mr", whose
    inertia is M (2 r)^2 / 12 = M r^2 / 3 (I_m1 = 1.654e-3, I_t1 = 5.967e-4 kg m^2). The
    printed formula M r^2 / 12 (a rod of length r) gives I_m1 = 4.135e-4 and
    I_t1 = 1.492e-4 kg m^2, which is what Table 2 lists (4.13e-4, 1.49e-4), so it is kept.
    """
    return mass * radius**2 / 12.0


def rotor_transverse_inertia(mass: float, radius: float) -> float:
    """Rotor inertia about a diameter, I_m23 / I_t23 of eqs. (33), (34): thin disk, M r^2 / 4."""
    return mass * radius**2 / 4.0


def body_inertia(t: Mapping[str, float]) -> tuple[float, float, float]:
    """Diagonal inertia (I_b11, I_b22, I_b33) of the TRMS body about O_b, eqs. (35)-(37).

    Thin rods about their end (m l^2 / 3), the counterweight as a point mass, and the shields as
    thin open shells (m r^2 about the own axis, m r^2 / 2 about a diameter) displaced by the
    beam lengths; the main shield axis is z_b, the tail shield axis is x_b.
    """
    rods_11 = t["m_b"] * t["l_b"] ** 2 / 3 + t["m_m"] * t["l_m"] ** 2 / 3 + t["m_t"] * t["l_t"] ** 2 / 3
    counterweight = t["m_cb"] * t["l_cb"] ** 2
    shields_offset = t["m_ms"] * t["l_m"] ** 2 + t["m_ts"] * t["l_t"] ** 2
    main_shield = t["m_ms"] * t["r_ms"] ** 2
    tail_shield = t["m_ts"] * t["r_ts"] ** 2
    i_b11 = rods_11 + counterweight + shields_offset + main_shield / 2 + tail_shield
    i_b22 = t["m_b"] * t["l_b"] ** 2 / 3 + counterweight + main_shield / 2 + tail_shield / 2
    i_b33 = (
        t["m_m"] * t["l_m"] ** 2 / 3
        + t["m_t"] * t["l_t"] ** 2 / 3
        + shields_offset
        + main_shield
        + tail_shield / 2
    )
    return i_b11, i_b22, i_b33


def pivot_inertia(t: Mapping[str, float]) -> float:
    """Pivoted beam about the yaw axis, eq. (38): thin rod of length h about its end."""
    return t["m_h"] * t["h"] ** 2 / 3


def body_mass(t: Mapping[str, float]) -> float:
    """Mass M_b of the TRMS body (beams, shields, counterweight), eq. (39)."""
    return t["m_m"] + t["m_t"] + t["m_b"] + t["m_ms"] + t["m_ts"] + t["m_cb"]


def aggregate_mass(t: Mapping[str, float]) -> float:
    """Mass M_a of the body plus both rotors, the parts with variable potential energy, eq. (40)."""
    return body_mass(t) + t["M_m"] + t["M_t"]


def _pitch_plane_moments(t: Mapping[str, float], with_rotors: bool) -> tuple[float, float]:
    """First moments (sum m y, sum m z) about O_b; the numerators of eqs. (41)-(44).

    The rotors lie on the y_b axis (eq. (44) assumption, revisited in section 3.5), so they add
    to the y moment only.
    """
    y_moment = t["l_m"] * (t["m_m"] / 2 + t["m_ms"]) - t["l_t"] * (t["m_t"] / 2 + t["m_ts"])
    if with_rotors:
        y_moment += t["l_m"] * t["M_m"] - t["l_t"] * t["M_t"]
    z_moment = -t["l_b"] * t["m_b"] / 2 - t["l_cb"] * t["m_cb"]
    return y_moment, z_moment


def body_centre_of_mass(t: Mapping[str, float]) -> tuple[float, float]:
    """Centre of mass (y_Gb, z_Gb) of the TRMS body, eqs. (41), (42)."""
    y_moment, z_moment = _pitch_plane_moments(t, with_rotors=False)
    return y_moment / body_mass(t), z_moment / body_mass(t)


def aggregate_centre_of_mass(t: Mapping[str, float]) -> tuple[float, float]:
    """Centre of mass (y_Ga, z_Ga) of the aggregate body, eqs. (43), (44).

    The extracted text of (43) is garbled; its numerator is
    l_m m_m / 2 + l_m M_m + l_m m_ms - l_t m_t / 2 - l_t M_t - l_t m_ts, over M_a.
    """
    y_moment, z_moment = _pitch_plane_moments(t, with_rotors=True)
    return y_moment / aggregate_mass(t), z_moment / aggregate_mass(t)


def intermediates(table1: Mapping[str, float] = TABLE1, *, as_published: bool = True) -> dict[str, float]:
    """Section-3.4 quantities (eqs. (33)-(44)) that enter eqs. (21b)-(21h).

    ``as_published=True`` applies the authors' l_cb -> l_m substitution
    (:func:`_as_computed_by_authors`); ``False`` uses ``table1`` as given.
    """
    t = _as_computed_by_authors(table1) if as_published else dict(table1)
    i_b11, i_b22, i_b33 = body_inertia(t)
    y_gb, z_gb = body_centre_of_mass(t)
    y_ga, z_ga = aggregate_centre_of_mass(t)
    return {
        "I_m23": rotor_transverse_inertia(t["M_m"], t["r_mr"]),
        "I_t23": rotor_transverse_inertia(t["M_t"], t["r_tr"]),
        "I_b11": i_b11,
        "I_b22": i_b22,
        "I_b33": i_b33,
        "I_p": pivot_inertia(t),
        "M_b": body_mass(t),
        "M_a": aggregate_mass(t),
        "y_Gb": y_gb,
        "z_Gb": z_gb,
        "y_Ga": y_ga,
        "z_Ga": z_ga,
    }


def pitch_inertia(q: Mapping[str, float], t: Mapping[str, float], i_t1: float) -> float:
    """I_psi, eq. (21h): I_b11 + I_m23 + I_t1 + M_m l_m^2 + M_t l_t^2."""
    return q["I_b11"] + q["I_m23"] + i_t1 + t["M_m"] * t["l_m"] ** 2 + t["M_t"] * t["l_t"] ** 2


def yaw_inertia(q: Mapping[str, float], t: Mapping[str, float]) -> float:
    """I_phi, eq. (21f): I_m23 + I_p + I_t23 + I_b22 + M_b h^2 (the part constant in psi)."""
    return q["I_m23"] + q["I_p"] + q["I_t23"] + q["I_b22"] + q["M_b"] * t["h"] ** 2


def yaw_cos2_inertia(q: Mapping[str, float], t: Mapping[str, float], i_m1: float) -> float:
    """I_c, eq. (21g): I_b33 + I_m1 - I_m23 - I_b22 + M_m d_m^2 + M_t d_t^2, d^2 = l^2 + h^2."""
    d_m2 = t["l_m"] ** 2 + t["h"] ** 2
    d_t2 = t["l_t"] ** 2 + t["h"] ** 2
    return q["I_b33"] + i_m1 - q["I_m23"] - q["I_b22"] + t["M_m"] * d_m2 + t["M_t"] * d_t2


def stable_pitch(g_c: float, g_s: float) -> float:
    """Stable root of the static balance (45), G_c sin psi - G_s cos psi = 0.

    The potential in (21a) is V = G_c cos psi + G_s sin psi = R cos(psi - atan2(G_s, G_c));
    (45) is dV/dpsi = 0 and the stable root is the minimum of V, psi = atan2(-G_s, -G_c).
    With G_c < 0 this is atan(G_s / G_c) in (-pi/2, pi/2); the root pi away is a maximum.
    """
    return math.atan2(-g_s, -g_c)


def from_geometry(table1: Mapping[str, float] = TABLE1, *, as_published: bool = True) -> dict[str, float]:
    """Lumped parameters of eqs. (21b)-(21h) and the steady pitch psi_eq of eq. (45).

    ``as_published=True`` reproduces Table 2's "est. value" column, which needs two departures
    from the printed equations:

    1. l_cb -> l_m in eqs. (35), (36), (42), (44), see :func:`_as_computed_by_authors`.
    2. I_psi (21h) and I_c (21g) take the *tuned* rotor spin inertias of Table 2
       (I_t1 = 3.24e-5, I_m1 = 1.72e-4) instead of eqs. (33)/(34) (1.492e-4, 4.135e-4):
       with (33)/(34) they come out 0.065195 and 0.053970 (print as 0.0652, 0.0540), with the
       tuned values 0.065078 and 0.053729 (print as 0.0651, 0.0537 as in Table 2). The
       returned I_m1, I_t1 are still eqs. (33)/(34), as in the est. column.

    ``as_published=False`` evaluates the printed equations with ``table1`` throughout.
    """
    t = _as_computed_by_authors(table1) if as_published else dict(table1)
    q = intermediates(table1, as_published=as_published)
    i_m1 = rotor_spin_inertia(t["M_m"], t["r_mr"])
    i_t1 = rotor_spin_inertia(t["M_t"], t["r_tr"])
    i_m1_in_sums = TABLE2_TUNED["I_m1"] if as_published else i_m1
    i_t1_in_sums = TABLE2_TUNED["I_t1"] if as_published else i_t1
    g_c = q["M_a"] * G * q["z_Ga"]
    g_s = q["M_a"] * G * q["y_Ga"]
    return {
        "I_m1": i_m1,
        "I_t1": i_t1,
        "I_psi": pitch_inertia(q, t, i_t1_in_sums),
        "I_phi": yaw_inertia(q, t),
        "I_c": yaw_cos2_inertia(q, t, i_m1_in_sums),
        "G_c": g_c,  # eq. (21b)
        "G_s": g_s,  # eq. (21c)
        "H_c": q["M_b"] * t["h"] * q["z_Gb"],  # eq. (21d)
        "H_s": q["M_b"] * t["h"] * q["y_Gb"],  # eq. (21e)
        "psi_eq": stable_pitch(g_c, g_s),
    }


def tuned_z_Ga(psi_0: float = TABLE2_TUNED["psi_eq"], table1: Mapping[str, float] = TABLE1) -> float:
    """Section 3.5: z_Ga = y_Ga cot psi_0 that makes (45) hold at the measured pitch psi_0.

    Only z_Ga is re-fitted because the main rotor's centre of mass lies below the y_b axis,
    which eq. (44) ignores; y_Ga does not involve l_cb, so the result is the same either way.
    """
    y_ga, _ = aggregate_centre_of_mass(table1)
    return y_ga / math.tan(psi_0)


def tuned_G_c(psi_0: float = TABLE2_TUNED["psi_eq"], table1: Mapping[str, float] = TABLE1) -> float:
    """G_c of eq. (21b) with the section-3.5 tuned z_Ga (paper: -0.2750 Nm)."""
    return aggregate_mass(table1) * G * tuned_z_Ga(psi_0, table1)
