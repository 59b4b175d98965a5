"""Distances from the priors (:mod:`trms.identify.discovery.nominal`) and the refit's coordinates
of a nominal parameter (:func:`trms.identify.discovery.candidates.nominal_param`)."""

from __future__ import annotations

import math

import pytest

from trms.identify.discovery.candidates import nominal_param
from trms.identify.discovery.nominal import PRIOR, farthest_from_prior, prior_distance


def test_prior_distance_is_in_prior_sds() -> None:
    # phi_0 has an absolute SD of 0.05 rad: 1.07 against -0.46 is 30.6 SDs
    assert PRIOR["phi_0"].sd == 0.05 and not PRIOR["phi_0"].relative
    assert prior_distance("phi_0", -0.46, 1.07) == pytest.approx(1.53 / 0.05)
    # I_phi has a relative SD of 10 %: a factor of e is 10 SDs, whichever way
    assert prior_distance("I_phi", 0.01, 0.01 * math.e) == pytest.approx(10.0)
    assert prior_distance("I_phi", 0.01, 0.01 / math.e) == pytest.approx(10.0)
    assert prior_distance("I_phi", 0.01, -0.01) == math.inf
    assert prior_distance("not_a_prior", 1.0, 5.0) == 0.0
    worst = farthest_from_prior(["phi_0", "I_phi"], {"phi_0": -0.46, "I_phi": 0.01}, {"phi_0": -0.45, "I_phi": 0.03})
    assert worst[0] == "I_phi" and worst[1] == pytest.approx(math.log(3.0) / 0.1)
    assert farthest_from_prior([], {}, {}) == ("", 0.0)


def test_a_nominal_parameter_keeps_the_physics_sign_not_the_values() -> None:
    # a friction is positive by its physics: log space, within a factor of 100
    p = nominal_param("f_vphi", 0.03)
    assert p.bounds == pytest.approx((3e-4, 3.0)) and p.scale is None
    # the cable rest angle may take either sign, whatever sign the value has now
    for value in (-0.46, 1.07):
        q = nominal_param("phi_0", value)
        assert q.bounds == (-math.inf, math.inf) and q.scale == pytest.approx(abs(value))
