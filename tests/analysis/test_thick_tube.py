"""The exact thick-walled tube: closed form, thin-wall limit, conservation, stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.analysis.hyperelastic import NeoHookean, StrainLookup, strain_lookup
from fabkit.analysis.thick_tube import inflate_thick_tube, thick_tube_pressure
from fabkit.errors import ValidationError

MU = 20e3


def _neo_lookup() -> StrainLookup:
    return StrainLookup(NeoHookean(mu=MU), elongation_at_break=9.0)


def _neo_closed_form(lam_a, ratio):
    lam_b = np.sqrt(1 + (lam_a**2 - 1) * ratio**2)
    return MU * (np.log(lam_a / lam_b) + 0.5 / lam_b**2 - 0.5 / lam_a**2)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.5e-3, 5e-3), st.floats(0.05e-3, 10e-3), st.floats(1.0, 8.0))
def test_neo_hookean_closed_form(d0, t0, lam_a):
    ratio = (d0 / 2) / (d0 / 2 + t0)
    p = thick_tube_pressure(_neo_lookup(), d0, t0, lam_a)
    assert p == pytest.approx(_neo_closed_form(lam_a, ratio), rel=1e-9, abs=1e-9)


def test_thin_wall_limit_is_algorithm_3_1_equilibrium():
    """As t0 / R -> 0 the exact tube tends to S(lam) t0 / (R lam^2), Alg. 3.1's equilibrium."""
    lookup = strain_lookup("ecoflex-00-30")
    d0, lam = 4e-3, np.array([1.1, 1.5, 2.0, 3.0])
    for rel_wall, tol in ((1e-2, 2e-2), (1e-3, 2e-3)):
        t0 = rel_wall * d0 / 2
        thin = lookup.model.stress(lam, "planar", "cauchy") * t0 / (d0 / 2 * lam**2)
        exact = thick_tube_pressure(lookup, d0, t0, lam)
        np.testing.assert_allclose(exact, thin, rtol=tol)


def test_material_area_conserved_and_pressure_monotone():
    r = inflate_thick_tube(2.8e-3, 3.85e-3, strain_lookup("ecoflex-00-30"), 1e6)
    area = r.material_area_m2
    np.testing.assert_allclose(area, area[0], rtol=1e-9)
    assert np.all(np.diff(r.pressure_pa) > 0)
    assert np.all(np.diff(r.diameter_m) > 0)
    # the inner surface is the most stretched fibre
    assert np.all(r.strain[1:] > r.outer_strain[1:])


def test_inverse_matches_forward():
    lookup = _neo_lookup()
    r = inflate_thick_tube(2e-3, 2e-3, lookup, 10e3, steps=50)
    assert r.stopped == "p_max"
    assert r.pressure_pa[-1] == pytest.approx(10e3)
    back = thick_tube_pressure(lookup, 2e-3, 2e-3, 1 + r.strain)
    np.testing.assert_allclose(back, r.pressure_pa, rtol=1e-5, atol=1.0)


def test_small_pressure_slope_is_linear_elastic_lame():
    """Small strain: plane-strain Lame, u(a)/a = p (1 + nu)/E [(1 - 2nu) + B^2/A^2] a^2/(B^2-a^2)
    with nu = 1/2: eps_a = p 3/(2E) B^2/(B^2 - A^2) = p B^2 / (2 mu (B^2 - A^2))."""
    lookup = _neo_lookup()
    A, B = 1.4e-3, 5.25e-3
    p = thick_tube_pressure(lookup, 2 * A, B - A, 1 + 1e-7)
    lame = 1e-7 * 2 * MU * (B**2 - A**2) / B**2  # the pressure for inner strain 1e-7
    assert p == pytest.approx(lame, rel=1e-5)


def test_stops_at_rupture_on_the_inner_surface():
    lookup = strain_lookup("ecoflex-00-30")
    r = inflate_thick_tube(2.8e-3, 3.85e-3, lookup, 1e7)
    assert r.stopped in ("rupture", "instability")
    assert 1 + r.strain[-1] <= lookup.top_stretch + 1e-12


def test_bad_input_names_the_parameter():
    with pytest.raises(ValidationError, match="wall0_m"):
        inflate_thick_tube(1e-3, -1.0, _neo_lookup(), 1e3)
    with pytest.raises(ValidationError, match="p_max_pa"):
        inflate_thick_tube(1e-3, 1e-3, _neo_lookup(), math.nan)
    with pytest.raises(ValidationError, match="inner_stretch"):
        thick_tube_pressure(_neo_lookup(), 1e-3, 1e-3, 0.5)
