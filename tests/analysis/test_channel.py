"""Algorithm 3.1 (thesis Sec. 3.2.1): iterative channel deformation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.analysis.channel import (
    P_ATM_PA,
    _reference_limit_pressure,
    deform_channel,
    deform_channel_reference,
    deform_channels,
    limit_pressure,
    solve_geometry,
)
from fabkit.analysis.hyperelastic import strain_lookup
from fabkit.cli.main import cli
from fabkit.errors import ValidationError

H, T = 2.8e-3, 1.5e-3  # a ribbed-segment-like channel: 2.8 mm bore, 1.5 mm wall
_LOOKUPS: dict[tuple, object] = {}


def lookup(key="ecoflex-00-30", model=None, mode="planar"):
    k = (key, model, mode)
    if k not in _LOOKUPS:
        _LOOKUPS[k] = strain_lookup(key, model, mode=mode)
    return _LOOKUPS[k]


def nh_limit(h, t, mu):
    """Analytic limit point of p_eq = 2 t mu (l^2 - l^-2) / (D l^2 - t), D = h + t."""
    d = h + t
    lam2 = (d + math.sqrt(d * d - t * t)) / t
    return 2 * t * mu * (lam2 - 1 / lam2) / (d * lam2 - t), math.sqrt(lam2)


@given(
    h=st.floats(1e-4, 1e-2),
    t=st.floats(1e-4, 1e-2),
    eps=st.floats(0.0, 5.0),
)
def test_closed_form_solve_satisfies_both_equations(h, t, eps):
    hh, tt = solve_geometry(h, t, eps)
    c = math.pi * (t / 2 + h + t / 2) * (1 + eps)
    assert hh == pytest.approx(c / math.pi - tt, rel=1e-12)
    wall0 = math.pi * ((h / 2 + t) ** 2 - h**2 / 4)
    assert math.pi * ((hh / 2 + tt) ** 2 - hh**2 / 4) == pytest.approx(wall0, rel=1e-9)


@pytest.mark.parametrize("key", ["ecoflex-00-30", "dragon-skin-30", "mold-star-15"])
def test_material_area_is_conserved_and_growth_is_monotone(key):
    r = deform_channel(H, T, lookup(key), 200e3, steps=200)
    area0 = math.pi * T * (H + T)
    np.testing.assert_allclose(r.material_area_m2, area0, rtol=1e-9)
    assert r.stop_index > 5
    assert np.all(np.diff(r.diameter_m) > 0)
    assert np.all(np.diff(r.wall_m) < 0)
    assert np.all(np.diff(r.strain) > 0)
    assert np.all(np.diff(r.area_m2) > 0)


@given(
    h=st.floats(0.5e-3, 10e-3),
    t=st.floats(0.3e-3, 5e-3),
    mode=st.sampled_from(["planar", "uniaxial"]),
    key=st.sampled_from(["ecoflex-00-30", "dragon-skin-10", "mold-star-30"]),
)
@settings(max_examples=40, deadline=None)
def test_small_pressure_slope_matches_the_algorithms_thin_wall_limit(h, t, mode, key):
    # first order: sigma = p h0/(2 t0), eps = sigma/E_mode and dh/deps = h0 + 2 t0 at eps = 0,
    # so dh/dp = h0 (h0 + 2 t0) / (2 t0 E_mode); E_mode = E (uniaxial) or 4E/3 (plane strain)
    lk = lookup(key, mode=mode)
    e_mode = lk.model.youngs_modulus_pa * (4 / 3 if mode == "planar" else 1.0)
    p = 1e-3 * lk.model.shear_modulus_pa * t / h
    r = deform_channel(h, t, lk, p, steps=1)
    slope = (r.diameter_m[1] - h) / p
    assert slope == pytest.approx(h * (h + 2 * t) / (2 * t * e_mode), rel=0.02)
    # the naive thin-wall h^2/(2 t E) misses the mid-wall and wall-thinning factor (h+2t)/h
    assert slope / (h**2 / (2 * t * e_mode)) == pytest.approx((h + 2 * t) / h, rel=0.02)


@pytest.mark.parametrize(("h", "t"), [(H, T), (5e-3, 0.8e-3), (1e-3, 2e-3)])
def test_neo_hookean_limit_pressure_is_analytic(h, t):
    lk = lookup(model="neo-hookean")
    p_star, lam_star = nh_limit(h, t, lk.model.mu)
    p, lam = limit_pressure(h, t, lk)
    assert p[0] == pytest.approx(p_star, rel=1e-6)
    assert lam[0] == pytest.approx(lam_star, rel=1e-4)
    assert _reference_limit_pressure(h, t, lk) == pytest.approx(p_star, rel=1e-6)


def test_thin_neo_hookean_tube_limit_tends_to_mu_t_over_r():
    lk = lookup("mold-star-15", model="neo-hookean")  # break stretch 5.4
    h, t = 10e-3, 1e-5  # t/D = 1e-3: the limit stretch (2 D/t)^(1/2) = 45 is beyond break
    p, _ = limit_pressure(h, t, lk)
    assert np.isinf(p[0])  # no limit point below rupture
    p_star, _ = nh_limit(h, t, lk.model.mu)
    assert p_star == pytest.approx(lk.model.mu * t / (h / 2 + t / 2), rel=2e-3)


def test_neo_hookean_tube_stops_at_its_limit_point():
    lk = lookup(model="neo-hookean")
    p_star, _ = nh_limit(H, T, lk.model.mu)
    r = deform_channel(H, T, lk, 2 * p_star, steps=400)
    assert r.stopped == "instability"
    step = 2 * p_star / 400
    assert r.pressure_pa[-1] <= p_star < r.pressure_pa[-1] + step
    assert r.limit_pressure_pa == pytest.approx(p_star, rel=1e-6)


def test_rupture_stops_a_thin_tube():
    lk = lookup("mold-star-30")  # neo-Hookean estimate, elongation at break 339 %
    h, t = 9e-3, 0.5e-3  # NH limit stretch 6.2 is beyond the break stretch 4.39
    r = deform_channel(h, t, lk, 1e6, steps=500)
    assert r.stopped == "rupture"
    assert np.isinf(r.limit_pressure_pa)
    assert r.strain[-1] < 3.39
    next_p = r.pressure_pa[-1] + 1e6 / 500
    assert next_p * r.diameter_m[-1] / (2 * r.wall_m[-1]) > lk.top_stress_pa


def test_reaches_p_max_and_reports_gauge_and_absolute_pressure():
    r = deform_channel(H, T, lookup(), 5e3, steps=10, p_atm_pa=P_ATM_PA)
    assert r.stopped == "p_max" and r.stop_index == 10
    np.testing.assert_allclose(r.pressure_pa, np.linspace(0, 5e3, 11))
    np.testing.assert_allclose(r.absolute_pressure_pa, r.pressure_pa + 101325.0)
    # the hoop stress uses the previous step's geometry (Algorithm 3.1 as written)
    np.testing.assert_allclose(
        r.stress_pa[1:], r.pressure_pa[1:] * r.diameter_m[:-1] / (2 * r.wall_m[:-1]), rtol=1e-12
    )
    np.testing.assert_allclose(r.area_m2, math.pi * r.diameter_m**2 / 4)


def test_increment_vector_matches_uniform_steps_and_stops_on_p_max():
    lk = lookup()
    uniform = deform_channel(H, T, lk, 6e3, steps=12)
    vector = deform_channel(H, T, lk, 6e3, increments=np.full(12, 500.0))
    np.testing.assert_allclose(vector.diameter_m, uniform.diameter_m, rtol=1e-12)
    over = deform_channel(H, T, lk, 6e3, increments=np.full(20, 700.0))
    assert over.stopped == "p_max" and over.pressure_pa[-1] == pytest.approx(6300.0)
    assert over.stop_index == 9


def test_more_iterations_converge_to_the_equilibrium():
    lk = lookup(model="neo-hookean")
    r = deform_channel(H, T, lk, 6e3, steps=20, iterations=200)
    lam = 1 + r.strain[1:]
    mu, d = lk.model.mu, H + T
    p_eq = 2 * T * mu * (lam**2 - lam**-2) / (d * lam**2 - T)
    np.testing.assert_allclose(p_eq, r.pressure_pa[1:], rtol=1e-5)
    lagged = deform_channel(H, T, lk, 6e3, steps=20)
    assert np.all(lagged.strain[1:] < r.strain[1:])  # one pass per step lags the equilibrium


@given(
    h=st.floats(0.5e-3, 8e-3),
    t=st.floats(0.3e-3, 4e-3),
    key=st.sampled_from(["ecoflex-00-30", "dragon-skin-30", "sorta-clear-40", "mold-star-15"]),
    mode=st.sampled_from(["planar", "uniaxial"]),
    p_max=st.floats(1e3, 3e5),
    iterations=st.sampled_from([1, 3]),
)
@settings(max_examples=40, deadline=None)
def test_vectorised_equals_scalar_reference(h, t, key, mode, p_max, iterations):
    lk = lookup(key, mode=mode)
    fast = deform_channel(h, t, lk, p_max, steps=60, iterations=iterations)
    ref = deform_channel_reference(h, t, lk, p_max, steps=60, iterations=iterations)
    assert (fast.stopped, fast.stop_index) == (ref.stopped, ref.stop_index)
    # the two paths order their float operations differently: equal to a few ulp (a draw
    # showed 2.9e-12 relative on one diameter), far below any physical difference
    for name in ("pressure_pa", "diameter_m", "wall_m", "strain", "stress_pa", "area_m2"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-10, atol=0)


def test_batch_rows_equal_single_channels():
    rng = np.random.default_rng(7)
    h = rng.uniform(1e-3, 6e-3, 50)
    t = rng.uniform(0.5e-3, 3e-3, 50)
    lk = lookup("dragon-skin-10")
    batch = deform_channels(h, t, lk, 40e3, steps=50)
    assert batch.diameter_m.shape == (50, 51)
    assert set(batch.stopped) <= {"p_max", "rupture", "instability"}
    assert len(set(batch.stopped)) > 1  # the sample spans stopping regimes
    for i in range(0, 50, 7):
        ref = deform_channel_reference(h[i], t[i], lk, 40e3, steps=50)
        row = batch[i]
        assert row.stopped == ref.stopped
        np.testing.assert_allclose(row.diameter_m, ref.diameter_m, rtol=1e-12)
        assert np.all(np.isnan(batch.diameter_m[i, row.stop_index + 1 :]))


def test_vectorised_limit_pressure_matches_a_table_scan():
    rng = np.random.default_rng(3)
    h = rng.uniform(0.5e-3, 8e-3, 30)
    t = rng.uniform(0.3e-3, 4e-3, 30)
    for key in ("ecoflex-00-30", "ecoflex-00-50", "dragon-skin-10", "sorta-clear-40"):
        lk = lookup(key)
        p, _ = limit_pressure(h, t, lk)
        ref = np.array([_reference_limit_pressure(a, b, lk) for a, b in zip(h, t, strict=True)])
        finite = np.isfinite(ref)
        assert np.array_equal(np.isfinite(p), finite)
        np.testing.assert_allclose(p[finite], ref[finite], rtol=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"diameter_m": 0.0}, "diameter_m"),
        ({"diameter_m": -1e-3}, "diameter_m"),
        ({"wall_m": -1e-3}, "wall_m"),
        ({"wall_m": float("nan")}, "wall_m"),
        ({"wall_m": "1.5mm"}, "wall_m"),  # text, not a number: a ValueError before
        ({"p_max_pa": 0.0}, "p_max_pa"),
        ({"steps": 0}, "steps"),
        ({"iterations": 0}, "iterations"),
        ({"increments": [100.0, -5.0]}, "increments"),
        ({"increments": [100.0, 100.0]}, "increments"),  # sums below p_max
    ],
)
def test_bad_inputs_name_the_parameter(kwargs, parameter):
    args = {"diameter_m": H, "wall_m": T, "p_max_pa": 1e3}
    args.update(kwargs)
    with pytest.raises(ValidationError) as err:
        deform_channel(
            args.pop("diameter_m"), args.pop("wall_m"), lookup(), args.pop("p_max_pa"), **args
        )
    assert err.value.parameter == parameter


# --------------------------------------------------------------------------------------------
# CLI

ARGS = ["analyze", "channel", "--diameter", "2.8mm", "--wall", "1.5mm", "--p-max", "10kPa"]


def test_cli_json_keys_and_units():
    result = CliRunner().invoke(cli, [*ARGS, "--steps", "20", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data) == {
        "pressure_pa",
        "diameter_m",
        "wall_m",
        "strain",
        "stress_pa",
        "area_m2",
        "stopped",
        "material",
        "model",
        "mode",
        "stop_index",
        "limit_pressure_pa",
        "fit_max_strain",
        "extrapolated",
        "steps",
        "iterations",
        "equilibrium_strain",
    }
    assert data["stop_index"] == 20 and len(data["extrapolated"]) == 21
    assert (data["steps"], data["iterations"]) == (20, 1)
    # as written, the strain lags the equilibrium the converged passes reach
    assert data["equilibrium_strain"] > data["strain"][-1]
    # the tube's limit point (None: none before rupture) lies above the p_max it reached
    assert data["limit_pressure_pa"] is None or data["limit_pressure_pa"] > 10e3
    assert data["diameter_m"][0] == pytest.approx(2.8e-3)
    assert data["pressure_pa"][-1] == pytest.approx(10e3)
    assert (data["stopped"], data["material"], data["model"]) == ("p_max", "ecoflex-00-30", "yeoh")


def test_cli_text_and_plot(tmp_path):
    png = tmp_path / "channel.png"
    runner = CliRunner()
    result = runner.invoke(cli, [*ARGS, "--material", "dragon-skin-10", "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert "stopped: p_max" in result.output and "step" in result.output
    assert png.read_bytes()[:4] == b"\x89PNG"
    refused = runner.invoke(cli, [*ARGS, "--plot", str(png)])
    assert refused.exit_code == 2


@pytest.mark.parametrize("bare", [["--diameter", "2.8"], ["--p-max", "60"]])
def test_cli_refuses_a_bare_number_for_a_length_or_pressure(bare):
    """2.8 would be 2.8 m and 60 would be 60 Pa: the unit must be given."""
    args = list(ARGS)
    args[args.index(bare[0]) + 1] = bare[1]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2
    assert f"error: {bare[0]} = '{bare[1]}': give the unit" in result.output


def test_cli_bad_value_is_one_line():
    result = CliRunner().invoke(cli, [*ARGS[:3], "-2.8mm", *ARGS[4:]])
    assert result.exit_code == 2
    # the option and the text the user gave, not the library's SI name and value
    assert "error: --diameter = '-2.8mm': must be > 0" in result.output


def test_channels_that_do_not_pair_up_and_a_bad_atmosphere_are_named():
    lookup = strain_lookup("ecoflex-00-30")
    with pytest.raises(ValidationError, match=r"diameter_m \(2,\), wall_m \(3,\)"):
        deform_channels([1e-3, 2e-3], [1e-3, 2e-3, 3e-3], lookup, 1e4)
    with pytest.raises(ValidationError, match=r"diameter_m = \[0.001, 'a'\]: expected a number"):
        deform_channels([1e-3, "a"], [1e-3, 2e-3], lookup, 1e4)
    with pytest.raises(ValidationError, match=r"diameter_m \(2,\), wall_m \(3,\)"):
        limit_pressure([1e-3, 2e-3], [1e-3, 2e-3, 3e-3], lookup)
    for p_atm in (float("nan"), -1.0, 0.0):
        with pytest.raises(ValidationError, match="p_atm_pa"):
            deform_channels(1e-3, 1e-3, lookup, 1e4, p_atm_pa=p_atm)
        with pytest.raises(ValidationError, match="p_atm_pa"):
            deform_channel_reference(1e-3, 1e-3, lookup, 1e4, p_atm_pa=p_atm)


def test_cli_iterations_converge_and_the_lag_is_said():
    """Algorithm 3.1 as written (one pass a step) depends on --steps near the limit point: the
    thesis' cylindrical channel at 21.4 kPa has mid-wall strain 0.56 at 100 steps against 1.29
    at equilibrium. The text says so and --iterations reaches it."""
    args = ["analyze", "channel", "--diameter", "2.8mm", "--wall", "3.85mm", "--p-max", "21.4kPa"]
    runner = CliRunner()
    text = runner.invoke(cli, args)
    assert text.exit_code == 0, text.output
    assert "lags the equilibrium at this pressure, 1.29" in text.output
    conv = json.loads(runner.invoke(cli, [*args, "--iterations", "200", "--json"]).output)
    assert conv["equilibrium_strain"] is None  # converged: nothing to compare with
    assert conv["strain"][-1] == pytest.approx(1.2945, rel=1e-3)
    fine = json.loads(runner.invoke(cli, [*args, "--steps", "2000", "--json"]).output)
    assert conv["strain"][-1] > fine["strain"][-1] > 0.56  # more steps lag less
    assert "lags" not in runner.invoke(cli, [*args, "--iterations", "200"]).output
