"""Geometry-derived parameters against the values printed in the paper (Table 2, section 3.5)."""

import math

import pytest

from trms.model import geometry

# Transcribed independently from the paper: Table 2, "est. value" column (psi_eq is psi_0).
PRINTED_TABLE2_ESTIMATED = {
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
PRINTED_TUNED_Z_GA = -0.0307  # m, section 3.5
PRINTED_TUNED_G_C = -0.2750  # Nm, section 3.5
PRINTED_PSI_0_MEASURED = -0.5093  # rad, section 3.5
REL_TOL = 0.01


def test_table2_constant_matches_paper() -> None:
    assert geometry.TABLE2_ESTIMATED == PRINTED_TABLE2_ESTIMATED


def test_returns_exactly_the_ten_keys() -> None:
    assert set(geometry.from_geometry()) == set(PRINTED_TABLE2_ESTIMATED)


@pytest.mark.parametrize("key", sorted(PRINTED_TABLE2_ESTIMATED))
def test_reproduces_table2_estimated(key: str) -> None:
    value = geometry.from_geometry()[key]
    assert value == pytest.approx(PRINTED_TABLE2_ESTIMATED[key], rel=REL_TOL)


@pytest.mark.parametrize("key", ["G_c", "H_c", "I_phi", "psi_eq"])
def test_printed_l_cb_does_not_reproduce_table2(key: str) -> None:
    """Documents the l_cb -> l_m discrepancy: the equations as printed miss Table 2 by > 5 %."""
    value = geometry.from_geometry(as_published=False)[key]
    assert abs(value / PRINTED_TABLE2_ESTIMATED[key] - 1) > 0.05


def test_tuned_z_Ga_and_G_c() -> None:
    assert geometry.tuned_z_Ga(PRINTED_PSI_0_MEASURED) == pytest.approx(PRINTED_TUNED_Z_GA, rel=REL_TOL)
    assert geometry.tuned_G_c(PRINTED_PSI_0_MEASURED) == pytest.approx(PRINTED_TUNED_G_C, rel=REL_TOL)


def test_tuned_z_Ga_puts_equilibrium_at_measured_pitch() -> None:
    q = geometry.intermediates()
    g_c = geometry.tuned_G_c(PRINTED_PSI_0_MEASURED)
    g_s = q["M_a"] * geometry.G * q["y_Ga"]
    assert geometry.stable_pitch(g_c, g_s) == pytest.approx(PRINTED_PSI_0_MEASURED, abs=1e-12)


@pytest.mark.parametrize("as_published", [True, False])
def test_H_signs_follow_eqs_21d_21e(as_published: bool) -> None:
    """H_c = M_b h z_Gb and H_s = M_b h y_Gb: counterweight below O_b, main side heavier."""
    q = geometry.intermediates(as_published=as_published)
    p = geometry.from_geometry(as_published=as_published)
    h = geometry.TABLE1["h"]
    assert p["H_c"] == pytest.approx(q["M_b"] * h * q["z_Gb"], rel=1e-12)
    assert p["H_s"] == pytest.approx(q["M_b"] * h * q["y_Gb"], rel=1e-12)
    assert q["z_Gb"] < 0 < q["y_Gb"]
    assert math.copysign(1, p["H_c"]) == math.copysign(1, PRINTED_TABLE2_ESTIMATED["H_c"])
    assert math.copysign(1, p["H_s"]) == math.copysign(1, PRINTED_TABLE2_ESTIMATED["H_s"])


def test_psi_eq_is_stable_root_of_eq_45() -> None:
    p = geometry.from_geometry()
    psi = p["psi_eq"]
    assert -math.pi / 2 < psi < math.pi / 2
    assert p["G_c"] * math.sin(psi) - p["G_s"] * math.cos(psi) == pytest.approx(0, abs=1e-12)
    # d2V/dpsi2 of V = G_c cos psi + G_s sin psi must be positive at a stable equilibrium.
    assert -p["G_c"] * math.cos(psi) - p["G_s"] * math.sin(psi) > 0
