"""A fit that frees a Coulomb level and the static level of the same axis works on the excess.

The model here is linear, ``y = f_cpsi g1 + f_spsi g2``, and refuses ``0 < f_spsi < f_cpsi`` as
the core does. ``g2`` is weak (a hundredth of ``g1``), as a Stribeck hump against the Coulomb
level, and the data put the optimum at ``f_cpsi = 4e-3``, above the static level the fit starts
from (1.2e-3): the trust region's first step in the core's coordinates moves the Coulomb level past
the static one, and the model refuses it.

For a linear model the covariance does not depend on the coordinates: with ``x = A w`` (``w`` the
fitted coordinates) ``J_w = J_x A`` and ``A (J_w^T J_w)^-1 A^T = (J_x^T J_x)^-1``. So the excess
fit's standard errors equal those of a fit of ``f_spsi`` directly (a model that does not refuse),
to the solver's convergence (least_squares' xtol 1e-8) and the forward differences' round-off
on a linear model: 1e-6 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from trms.identify.discovery.candidates import Param
from trms.identify.discovery.excess import Excess
from trms.identify.discovery.shooting import fit_params
from trms.identify.fitting import fit

T = np.linspace(0.0, 10.0, 400)
G1, G2 = np.tanh(np.sin(T)), 0.01 * np.exp(-np.sin(2.0 * T) ** 2)
TRUE = {"f_cpsi": 4e-3, "f_spsi": 4.5e-3}
SIGMA = 1e-5
MEASURED = TRUE["f_cpsi"] * G1 + TRUE["f_spsi"] * G2 + SIGMA * np.random.default_rng(3).standard_normal(T.size)
PARAMS = (Param("f_cpsi", (1e-6, 0.05), (1e-3,)), Param("f_spsi", (1e-6, 0.05), (1.1e-3,)))
START = {"f_cpsi": 1e-3, "f_spsi": 1.2e-3}


def _model(values, seen=None):
    if seen is not None:
        seen.append(dict(values))
    if 0.0 < values["f_spsi"] < values["f_cpsi"]:
        raise ValueError("f_spsi must be 0 (off) or at least the Coulomb level f_cpsi")
    return values["f_cpsi"] * G1 + values["f_spsi"] * G2


def test_the_excess_fit_never_asks_the_model_for_a_refused_point():
    seen: list[dict[str, float]] = []
    result = fit_params(lambda v: _model(v, seen), MEASURED, PARAMS, START, weights=1.0 / SIGMA)
    assert result.names == ("f_cpsi", "f_spsi")
    assert all(v["f_spsi"] >= v["f_cpsi"] for v in seen)
    for name, value in TRUE.items():
        assert abs(result.values[name] - value) < 4.0 * result.stderr[name]


def test_a_fit_of_the_static_level_itself_would_be_refused():
    """The case the excess exists for: the same fit in the core's coordinates fails."""
    names = [p.name for p in PARAMS]
    with pytest.raises(Exception, match="Coulomb level"):
        fit(_model, MEASURED, names, START, {p.name: p.bounds for p in PARAMS}, weights=1.0 / SIGMA)


def _sensitivity(values):
    return _model(values), np.stack([G1, G2], axis=-1)


def test_standard_errors_are_those_of_the_static_level_itself():
    analytic = {"sensitivity": _sensitivity, "analytic": ("f_cpsi", "f_spsi")}
    excess = fit_params(_model, MEASURED, PARAMS, START, weights=1.0 / SIGMA, **analytic)
    direct = fit(lambda v: v["f_cpsi"] * G1 + v["f_spsi"] * G2, MEASURED, ["f_cpsi", "f_spsi"],
                 dict(excess.values), weights=1.0 / SIGMA, **analytic)
    for name in TRUE:
        assert excess.values[name] == pytest.approx(direct.values[name], rel=1e-6)
        assert excess.stderr[name] == pytest.approx(direct.stderr[name], rel=1e-6)
    assert excess.correlation[0, 1] == pytest.approx(direct.correlation[0, 1], abs=1e-6)


def test_analytic_columns_follow_the_chain_rule():
    """Columns dy/df_c and dy/df_s given by a sensitivity model: the same fit as by differences."""
    by_differences = fit_params(_model, MEASURED, PARAMS, START, weights=1.0 / SIGMA)
    analytic = fit_params(_model, MEASURED, PARAMS, START, weights=1.0 / SIGMA,
                          sensitivity=_sensitivity, analytic=("f_cpsi", "f_spsi"))
    for name in TRUE:
        assert analytic.values[name] == pytest.approx(by_differences.values[name], rel=1e-6)
        assert analytic.stderr[name] == pytest.approx(by_differences.stderr[name], rel=2e-4)


def test_a_pair_with_one_analytic_column_goes_to_differences():
    run, covered = Excess.of(["f_cpsi", "f_spsi", "I_psi"]).sensitivity(
        lambda v: (np.zeros(3), np.zeros((3, 2))), ("f_cpsi", "I_psi"))
    assert covered == ("I_psi",)
    assert run({"f_cpsi": 1e-3, "df_spsi": 1e-3, "I_psi": 0.07})[1].shape == (3, 1)


def test_only_a_fitted_pair_is_reparametrised():
    assert not Excess.of(["f_spsi", "I_psi"])
    assert Excess.of(["f_cphi", "f_sphi", "f_spsi"]).pairs == {"f_sphi": "f_cphi"}
    assert Excess.of(["f_cpsi", "f_spsi"]).admissible({"f_cpsi": 2e-3, "f_spsi": 1e-3})["f_spsi"] > 2e-3
