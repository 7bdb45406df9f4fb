"""Hyperelastic models and STRAINLOOKUP (thesis Algorithm 3.1, line 8)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.analysis.hyperelastic import (
    MAX_STRETCH,
    MODES,
    MooneyRivlin,
    NeoHookean,
    Ogden,
    StrainLookup,
    Yeoh,
    fits_plot_png,
    model_for,
    model_from_fit,
    strain_lookup,
)
from fabkit.errors import SolverError, ValidationError
from fabkit.materials import all_materials, get_material

ELASTOMERS = [m.key for m in all_materials() if m.hyperelastic]
# elastomers with data-sheet rupture limits (a lookup needs one)
BREAKABLE = [
    m.key
    for m in all_materials()
    if m.hyperelastic and (m.tensile_strength_pa is not None or m.elongation_at_break is not None)
]
MODELS = [
    NeoHookean(1.5e4),
    MooneyRivlin(2.0e4, 5.0e3),
    Yeoh(7.84e3, 105.0, -0.92),
    Ogden((3.0e4, -2.0e3), (1.8, -2.5)),
]
STRETCH = np.linspace(0.6, 4.0, 41)
# dW/dl = (number of loaded directions) * nominal stress
LOADED = {"uniaxial": 1.0, "equibiaxial": 2.0, "planar": 1.0}
# small-strain slope d cauchy / d stretch at l = 1, in units of E = 3 mu
SLOPE_OVER_E = {"uniaxial": 1.0, "equibiaxial": 2.0, "planar": 4.0 / 3.0}


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("mode", MODES)
def test_nominal_stress_is_the_energy_derivative(model, mode):
    h = 1e-6
    dw = (model.energy(STRETCH + h, mode) - model.energy(STRETCH - h, mode)) / (2 * h)
    np.testing.assert_allclose(
        LOADED[mode] * model.nominal(STRETCH, mode), dw, rtol=1e-6, atol=1e-6
    )


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("mode", MODES)
def test_small_strain_slope_gives_youngs_modulus(model, mode):
    h = 1e-6
    slope = (model.cauchy(1 + h, mode) - model.cauchy(1 - h, mode)) / (2 * h)
    assert slope == pytest.approx(SLOPE_OVER_E[mode] * model.youngs_modulus_pa, rel=1e-6)
    assert model.cauchy(1.0, mode) == pytest.approx(0.0, abs=1e-9)


def test_modulus_formulas():
    assert MooneyRivlin(2.0e4, 5.0e3).youngs_modulus_pa == pytest.approx(6 * 2.5e4)
    assert Yeoh(7.0e3, 1.0, 2.0).youngs_modulus_pa == pytest.approx(6 * 7.0e3)
    assert NeoHookean(1.0e4).youngs_modulus_pa == pytest.approx(3.0e4)
    assert Ogden((3.0e4, -2.0e3), (1.8, -2.5)).youngs_modulus_pa == pytest.approx(
        1.5 * (3.0e4 * 1.8 + 2.0e3 * 2.5)
    )


@pytest.mark.parametrize("key", ELASTOMERS)
def test_models_agree_with_the_database_modulus(key):
    for fit in get_material(key).hyperelastic:
        assert model_from_fit(fit).youngs_modulus_pa == pytest.approx(fit.youngs_modulus_pa)


@pytest.mark.parametrize("mode", MODES)
def test_special_cases_reduce_to_neo_hookean(mode):
    nh = NeoHookean(2.0e4)
    for other in (MooneyRivlin(1.0e4, 0.0), Yeoh(1.0e4), Ogden((2.0e4,), (2.0,))):
        np.testing.assert_allclose(
            other.cauchy(STRETCH, mode), nh.cauchy(STRETCH, mode), rtol=1e-12
        )


def test_known_closed_forms():
    lam = np.linspace(1.0, 5.0, 9)
    nh = NeoHookean(1.0e4)
    np.testing.assert_allclose(nh.uniaxial_nominal(lam), 1e4 * (lam - lam**-2))
    np.testing.assert_allclose(nh.equibiaxial_cauchy(lam), 1e4 * (lam**2 - lam**-4))
    np.testing.assert_allclose(nh.planar_cauchy(lam), 1e4 * (lam**2 - lam**-2))
    mr = MooneyRivlin(1.0e4, 3.0e3)
    np.testing.assert_allclose(
        mr.uniaxial_nominal(lam), 2 * (lam - lam**-2) * (1.0e4 + 3.0e3 / lam), rtol=1e-12
    )


def test_stress_is_vectorised_and_checks_stretch():
    m = NeoHookean(1.0e4)
    assert m.cauchy(np.ones((3, 4)) * 1.5).shape == (3, 4)
    with pytest.raises(ValidationError) as err:
        m.cauchy([1.0, -0.5])
    assert err.value.parameter == "stretch"
    with pytest.raises(ValidationError) as err:
        m.cauchy(1.2, mode="shear")
    assert err.value.parameter == "mode"


def test_model_for_prefers_yeoh_and_honours_a_request():
    assert model_for("ecoflex-00-30").name == "yeoh"
    assert model_for("Ecoflex 00-30", "neo-hookean").mu == pytest.approx(1.52e4)
    assert model_for("mold-star-15").name == "neo-hookean"
    with pytest.raises(ValidationError):
        model_for("mold-star-15", "ogden")
    with pytest.raises(ValidationError) as err:
        model_for("acetal")
    assert err.value.parameter == "material"


def test_invalid_coefficients_are_refused():
    with pytest.raises(ValidationError):
        NeoHookean(-1.0)
    with pytest.raises(ValidationError):
        Ogden((1.0e4,), (2.0, 3.0))


# --------------------------------------------------------------------------------------------
# STRAINLOOKUP


@pytest.mark.parametrize("key", BREAKABLE)
@pytest.mark.parametrize("mode", ["planar", "uniaxial"])
def test_lookup_is_monotone_and_inverts_the_forward_curve(key, mode):
    lookup = strain_lookup(key, mode=mode)
    assert lookup.is_monotone
    strain = np.linspace(0.0, lookup.top_stretch - 1.0, 997)
    stress = lookup.stress_at(strain)
    # linear interpolation: ~1e-7 on rising curves, worst (1e-5) next to a flat limit point
    np.testing.assert_allclose(lookup(stress), strain, rtol=2e-5, atol=1e-9)


@given(
    key=st.sampled_from(["ecoflex-00-30", "dragon-skin-10", "sorta-clear-40", "mold-star-30"]),
    frac=st.floats(0.0, 1.0),
)
@settings(max_examples=60, deadline=None)
def test_lookup_round_trip_on_stress(key, frac):
    lookup = _lookup(key)
    stress = frac * lookup.top_stress_pa
    back = lookup.stress_at(lookup(stress))
    assert back == pytest.approx(stress, rel=1e-5, abs=1e-6 * lookup.top_stress_pa)


_CACHE: dict[str, StrainLookup] = {}


def _lookup(key: str) -> StrainLookup:
    if key not in _CACHE:
        _CACHE[key] = strain_lookup(key)
    return _CACHE[key]


def test_lookup_flags_rupture_and_limit_points():
    # Yeoh fit of Ecoflex 00-30 with C30 < 0: the planar Cauchy curve peaks below break
    eco = _lookup("ecoflex-00-30")
    assert eco.top_reason == "instability"
    assert eco.top_stretch < 1 + get_material("ecoflex-00-30").elongation_at_break
    # Dragon Skin 30 breaks (elongation at break 364 %) on a rising curve
    ds = strain_lookup("dragon-skin-30")
    assert ds.top_reason == "rupture"
    assert ds.top_stretch == pytest.approx(1 + 3.64)
    above = ds.top_stress_pa * 1.01
    assert np.isnan(ds.strain(above))
    assert ds.exceeds([0.5 * ds.top_stress_pa, above]).tolist() == [False, True]
    with pytest.raises(SolverError, match="rupture"):
        ds(above)


def test_lookup_stops_at_the_tensile_strength():
    lookup = StrainLookup(NeoHookean(1.0e5), mode="uniaxial", tensile_strength_pa=2.0e5)
    # nominal mu (l - l^-2) = TS: l = 2.206...; the table ends within one grid step below
    lam = lookup.top_stretch
    assert 1.0e5 * (lam - lam**-2) <= 2.0e5
    step = (21.0 - 1.0) / (lookup.points - 1)
    lam_next = lam + step
    assert 1.0e5 * (lam_next - lam_next**-2) > 2.0e5
    assert lookup.top_reason == "rupture"


def test_lookup_needs_rupture_data_and_tension():
    with pytest.raises(ValidationError) as err:
        strain_lookup("silicone-tubing")
    assert "tensile_strength_pa" in err.value.parameter
    lookup = _lookup("dragon-skin-10")
    with pytest.raises(ValidationError) as err:
        lookup(-1.0)
    assert err.value.parameter == "stress"


def test_extrapolation_flag_uses_the_fit_range():
    nh = strain_lookup("ecoflex-00-30", "neo-hookean")
    assert nh.extrapolated([0.2, 0.6]).tolist() == [False, True]


def test_fits_plot_png():
    data = fits_plot_png("ecoflex-00-30")
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValidationError):
        fits_plot_png("acetal")


def test_materials_plot_command(tmp_path):
    from click.testing import CliRunner

    from fabkit.cli.materials_plot import plot

    out = tmp_path / "fits.png"
    runner = CliRunner()
    result = runner.invoke(plot, ["dragon-skin-30", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:4] == b"\x89PNG"
    again = runner.invoke(plot, ["dragon-skin-30", "--out", str(out)])
    assert again.exit_code != 0
    assert runner.invoke(plot, ["dragon-skin-30", "--out", str(out), "--force"]).exit_code == 0


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Yeoh(1e4, float("nan")), "C20"),
        (lambda: Yeoh(1e4, 0.0, float("inf")), "C30"),
        (lambda: MooneyRivlin(1e4, float("nan")), "C01"),
        (lambda: Ogden((1e4,), (float("inf"),)), "alpha_1"),
        (lambda: Ogden((float("nan"), 1e4), (2.0, 3.0)), "mu_1"),
    ],
)
def test_every_coefficient_is_finite(make, name):
    """Only the small-strain modulus was checked, so a NaN higher term gave NaN stresses."""
    with pytest.raises(ValidationError, match=rf"{name} = .*: must be a finite number"):
        make()


@pytest.mark.parametrize("stretch", [1e101, 1e-200, 2 * MAX_STRETCH, 0.5 / MAX_STRETCH, 0.0])
def test_stretches_beyond_the_domain_are_refused(stretch):
    """Far past rupture the fits' powers overflowed: a Yeoh fit gave NaN at 1e101 and 1e-200."""
    with pytest.raises(ValidationError, match=r"stretch = .*: stretches must be finite, from"):
        Yeoh(1e4, -10.0, 1.0).cauchy([1.0, stretch])


@pytest.mark.parametrize("key", [m.key for m in all_materials() if m.hyperelastic])
def test_every_fit_stays_finite_over_the_whole_stretch_domain(key):
    """Every fit in the database, in every mode, gives finite stresses and energies from
    1 / MAX_STRETCH to MAX_STRETCH (no overflow, no NaN)."""
    lam = np.geomspace(1.0 / MAX_STRETCH, MAX_STRETCH, 241)
    for fit in get_material(key).hyperelastic:
        model = model_from_fit(fit)
        for mode in ("uniaxial", "equibiaxial", "planar"):
            with np.errstate(all="raise"):
                assert np.all(np.isfinite(model.cauchy(lam, mode))), (key, fit.model, mode)
                assert np.all(np.isfinite(model.energy(lam, mode))), (key, fit.model, mode)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"elongation_at_break": 1.0, "points": 100.0}, "points"),
        ({"elongation_at_break": 1.0, "points": None}, "points"),
        ({"elongation_at_break": "1"}, "elongation_at_break"),
    ],
)
def test_strain_lookup_arguments_are_validated(kw, name):
    with pytest.raises(ValidationError, match=rf"{name} = "):
        StrainLookup(NeoHookean(1e4), **kw)


def test_a_tensile_strength_passed_at_once_is_named():
    """It said the stress curve 'does not rise from the undeformed state'."""
    with pytest.raises(ValidationError, match=r"tensile_strength_pa = 1 is passed at the first"):
        StrainLookup(NeoHookean(1e4), tensile_strength_pa=1.0)(0.5)
