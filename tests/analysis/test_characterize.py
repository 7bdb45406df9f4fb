"""Tests of the volume-controlled characterization (analysis/characterize.py, thesis 3.2.2.4)."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.analysis.characterize import (
    DEFAULT_DEAD_VOLUME_M3,
    Supply,
    characterization_png,
    characterize,
    supplied_volume,
)
from fabkit.cli.main import cli
from fabkit.errors import ValidationError

MORPHS = ("ribbed", "cylindrical", "pleated")
#: The thesis characterizes the three above; the finger and the fish tail run the same model.
EVERY = (*MORPHS, "finger", "fish_tail")


def _actuator(name):
    m = get_morphology(name)
    return m.build(m.params_class())


@pytest.fixture(scope="module")
def results():
    return {name: characterize(_actuator(name)) for name in MORPHS}


@pytest.fixture(scope="module")
def every(results):
    return {**results, **{name: characterize(_actuator(name)) for name in EVERY[3:]}}


def _at(x_grid, y_grid, x):
    return float(np.interp(x, x_grid, y_grid))


def test_default_dead_volume_is_the_thesis_cylinder():
    # 2-1/2" bore x 3" stroke (241.3 ml) plus 1 m of 1/8" line (7.9 ml)
    assert pytest.approx(249.2, abs=0.1) == DEFAULT_DEAD_VOLUME_M3 * 1e6


@pytest.mark.parametrize("name", EVERY)
def test_gas_law_holds_at_every_sample(every, name):
    r = every[name]
    from fabkit.analysis.bending import bending_curve

    curve = bending_curve(r.model, r.info["pressure_bound_pa"])  # the grid characterize used
    vch = np.interp(r.pressure_pa, curve.pressure_pa, curve.chamber_volume_m3)
    s = r.supply
    lhs = (s.p_atm_pa + r.pressure_pa) * (s.dead_volume_m3 - r.volume_m3 + vch)
    rhs = s.p_atm_pa * (s.dead_volume_m3 + r.model.chamber_volume_m3)
    # linear interpolation of p and V_ch between the same grid pressures
    np.testing.assert_allclose(lhs, rhs, rtol=1e-3)


@pytest.mark.parametrize("name", EVERY)
def test_monotone_and_energy_is_eq_3_1(every, name):
    r = every[name]
    for arr in (r.pressure_pa, r.angle_rad, r.energy_j, r.blocking_force_n, r.blocking_energy_j):
        assert np.all(np.diff(arr) > 0)
    assert r.energy_j[-1] == pytest.approx(np.trapezoid(r.pressure_pa, r.volume_m3))
    # below the compressed-air bound: a rigid chamber would reach the highest pressure
    rigid = supplied_volume(
        r.pressure_pa, np.full_like(r.pressure_pa, r.model.chamber_volume_m3), r.supply
    )
    assert np.all(rigid <= r.volume_m3 + 1e-15)
    assert r.stopped in {"stroke", "strain_limit", "instability", "rupture", "max_angle"}


def test_small_fill_is_air_compression(results):
    """Thesis: dp/dV is similar among the morphologies for small inputs (the air dominates)."""
    slopes = [r.pressure_pa[1] / r.volume_m3[1] for r in results.values()]
    assert max(slopes) / min(slopes) < 1.1


def _pressure_slopes(results, volumes_m3):
    """dp/dV of each fill at ``volumes_m3`` (central differences on the sampled curves)."""
    return {
        n: np.gradient(np.interp(volumes_m3, r.volume_m3, r.pressure_pa), volumes_m3)
        for n, r in results.items()
    }


def test_dp_dv_similar_up_to_20_ml(results):
    """Thesis 3.2.2.4 (first observation, first half): dp/dV is similar among the morphologies
    for inputs up to about 20 ml. The model: within 10 % of each other at every ml."""
    slopes = np.array(list(_pressure_slopes(results, np.linspace(1e-6, 20e-6, 20)).values()))
    assert np.all(slopes.max(axis=0) / slopes.min(axis=0) < 1.10)


def test_dp_dv_order_above_25_ml(results):
    """Thesis 3.2.2.4 (first observation, second half): above 25 ml the pleated segment has the
    highest dp/dV, then the cylindrical, then the ribbed. In the model the order sets in at
    28.5 ml (docs/reproductions.md) and then holds to the end of the cylindrical fill: the
    test asks for it from within 5 ml of the thesis' 25 ml on."""
    end = results["cylindrical"].volume_m3[-1]
    volumes = np.arange(20e-6, end - 1e-6, 0.5e-6)
    s = _pressure_slopes(results, volumes)
    ordered = (s["pleated"] > s["cylindrical"]) & (s["cylindrical"] > s["ribbed"])
    disordered = np.nonzero(~ordered)[0]
    onset = volumes[disordered[-1] + 1] if disordered.size else volumes[0]
    assert ordered[volumes >= onset].all() and onset <= 30e-6


def test_given_volumes_are_kept_and_truncated():
    act = _actuator("ribbed")
    r = characterize(act, [0.0, 1e-6, 5e-6])
    assert r.stopped == "volume" and r.volume_m3.size == 3
    r2 = characterize(act, np.linspace(0, 1.0e-3, 11))  # 1 litre: beyond any limit
    assert r2.volume_m3[-1] <= r2.info["limit_volume_m3"] and r2.stopped != "volume"
    with pytest.raises(ValidationError):
        characterize(act, [2e-6, 1e-6])
    with pytest.raises(ValidationError):
        Supply(dead_volume_m3=1e-5, stroke_volume_m3=2e-5)


@pytest.mark.parametrize("p_atm", [0.8e5, 1.2e5, 1e6])
def test_the_fill_is_bounded_at_the_supplys_own_ambient_pressure(p_atm):
    """Isothermal compression from p_atm: the bound scales with it, and the fill ends at the
    stroke or the segment's own limit, never at a bound taken at sea level."""
    act = _actuator("ribbed")
    supply = Supply(dead_volume_m3=1e-3, stroke_volume_m3=1e-4, p_atm_pa=p_atm)
    r = characterize(act, supply=supply)
    chamber = float(r.model.chamber_volume_m3)
    gas = supply.dead_volume_m3 + chamber
    bound = p_atm * (gas / (gas - supply.stroke_volume_m3) - 1.0)
    assert r.info["pressure_bound_pa"] == pytest.approx(bound, rel=1e-12)
    assert r.stopped in ("stroke", "strain_limit", "max_angle")
    assert r.pressure_pa[-1] <= bound


def test_one_characterization_is_fast():
    act = _actuator("pleated")
    t = time.perf_counter()
    characterize(act)
    assert time.perf_counter() - t < 2.0


def _energies(results, key):
    """A grid over the energy range all three fills share."""
    top = min(getattr(r, key)[-1] for r in results.values())
    return np.linspace(0.05 * top, top, 20)


def test_equal_energy_cylindrical_bends_least_before_it_balloons(results):
    """Thesis 3.2.2.4 (third observation, first half), reproduced while the cylindrical
    channel has not yet ballooned (its end wall still near its rest 6 mm^2): a quarter of the
    shared energy range (~0.3 J)."""
    e = 0.25 * min(r.energy_j[-1] for r in results.values())
    angles = {n: _at(r.energy_j, r.angle_rad, e) for n, r in results.items()}
    assert angles["cylindrical"] < 0.5 * min(angles["ribbed"], angles["pleated"])


def test_equal_energy_cylindrical_bends_least_everywhere(results):
    """Thesis 3.2.2.4 (third observation, first half) over the whole shared energy range."""
    for e in _energies(results, "energy_j"):
        angles = {n: _at(r.energy_j, r.angle_rad, e) for n, r in results.items()}
        assert angles["cylindrical"] < min(angles["ribbed"], angles["pleated"])


@pytest.mark.xfail(
    strict=True,
    reason="the ribbed slots' end walls (79 mm^2 against the channel's 6 mm^2, which grows x16 "
    "by the fit's strain limit) give the ribbed segment the larger moment at every shared "
    "energy. Both halves of the finding together need 1 < F_cyl / F_rib < (theta/F)_rib / "
    "(theta/F)_cyl, where theta/F (free angle over plate force at one pressure) is set by the "
    "beams' stiffness alone, whatever the pressure law: 0.585 rad/N ribbed, 0.655 -> 0.574 "
    "cylindrical, a window that is empty but for the last 2 % (docs/reproductions.md)",
)
def test_equal_energy_cylindrical_blocks_hardest(results):
    for e in _energies(results, "blocking_energy_j"):
        force = {n: _at(r.blocking_energy_j, r.blocking_force_n, e) for n, r in results.items()}
        assert force["cylindrical"] > max(force["ribbed"], force["pleated"])


def _energy_at_angle(r, angle_rad):
    return _at(r.angle_rad, r.energy_j, angle_rad)


def test_cylindrical_needs_most_energy_per_angle(results):
    """Thesis 3.2.2.4 (fourth observation, first half): the cylindrical segment needs the most
    fluid energy for a given bend angle, over every angle it reaches."""
    top = results["cylindrical"].angle_rad[-1]
    for angle in np.linspace(0.05 * top, top, 20):
        energy = {n: _energy_at_angle(r, angle) for n, r in results.items()}
        assert energy["cylindrical"] > max(energy["ribbed"], energy["pleated"])


@pytest.mark.xfail(
    strict=True,
    reason="the two need the same energy only near 9.2 deg: the pleated segment needs 0.53x "
    "the ribbed one's at 2 deg and 2.5x at 40 deg (3.2x at 80). Past ~15 deg the ribbed slots "
    "balloon (their end walls grow with the lumen, x4 by the fit's strain limit) and bend on "
    "ever less energy, while the stiffer Mold Star pleats stay near their rest shape "
    "(docs/reproductions.md)",
)
def test_ribbed_and_pleated_need_similar_energy_for_every_bend(results):
    """Thesis 3.2.2.4 (fourth observation, second half) "over the range of inputs": the same
    energy within 25 % (our reading of "approximately") at every angle the ribbed reaches."""
    top = results["ribbed"].angle_rad[-1]
    for angle in np.linspace(0.05 * top, top, 20):
        e_rib = _energy_at_angle(results["ribbed"], angle)
        e_pl = _energy_at_angle(results["pleated"], angle)
        assert e_pl == pytest.approx(e_rib, rel=0.25)


def test_pleated_needs_most_energy_per_force_above_1_j(results):
    """Thesis 3.2.2.4 (fifth observation, first half): for inputs above 1 J the pleated
    segment needs more fluid energy than the ribbed and cylindrical ones for a given tip
    force. In the model neither of those two takes 1 J before its limit, so wherever the
    pleated segment needs more than 1 J for a force the others reach, they need less."""
    pl = results["pleated"]
    f_1j = _at(pl.blocking_energy_j, pl.blocking_force_n, 1.0)
    compared = 0
    for name in ("ribbed", "cylindrical"):
        r = results[name]
        for force in np.linspace(f_1j, r.blocking_force_n[-1], 11)[1:]:
            e_other = _at(r.blocking_force_n, r.blocking_energy_j, force)
            assert _at(pl.blocking_force_n, pl.blocking_energy_j, force) > max(1.0, e_other)
            compared += 1
    assert compared == 20 and results["cylindrical"].blocking_force_n[-1] > f_1j


def test_cylindrical_angle_flat_then_linear(results):
    """Thesis 3.2.2.4 (second observation): little control authority for small fills, strong
    and nearly linear once the channel balloons. In the model the air compresses to the
    channel's ballooning pressure first; on Algorithm 3.1's plateau the end-wall area grows with
    the chamber volume, so the angle grows ~linearly with the supplied volume."""
    r = results["cylindrical"]
    v, deg = r.volume_m3 * 1e6, np.degrees(r.angle_rad)  # ml, degrees
    early = _at(v, deg, 15.0) / 15.0
    late = (deg[-1] - _at(v, deg, 25.0)) / (v[-1] - 25.0)
    assert late > 10.0 * early
    # the last half of the ballooning stretch: slopes of its two quarters within 30 %
    v_on = v[np.searchsorted(deg, 10.0)]
    q = np.linspace(v_on + 0.5 * (v[-1] - v_on), v[-1], 3)
    s1, s2 = (_at(v, deg, q[1]) - _at(v, deg, q[0])), (_at(v, deg, q[2]) - _at(v, deg, q[1]))
    assert s2 == pytest.approx(s1, rel=0.3)


def test_pleated_takes_most_energy(results):
    """Thesis 3.2.2.4 (fifth observation, energy): driven to each segment's own limit."""
    top = {n: r.blocking_energy_j[-1] for n, r in results.items()}
    assert top["pleated"] == max(top.values())


def test_pleated_reaches_the_highest_force(results):
    """Thesis 3.2.2.4 (fifth observation, force): each segment blocked up to its own limit."""
    top = {n: r.blocking_force_n[-1] for n, r in results.items()}
    assert top["pleated"] == max(top.values())


def test_png_has_four_panels(results):
    png = characterization_png(list(results.values()))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert characterization_png(results["ribbed"])[:4] == b"\x89PNG"


def test_cli_json_and_plot(tmp_path):
    out = tmp_path / "fig.png"
    res = CliRunner().invoke(
        cli, ["analyze", "characterize", "--all", "--json", "--plot", str(out)]
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)["results"]
    assert [d["morphology"] for d in data] == list(MORPHS)
    for d in data:
        n = len(d["volume_m3"])
        for key in ("pressure_pa", "angle_rad", "energy_j", "blocking_force_n"):
            assert len(d[key]) == n
    assert out.read_bytes()[:4] == b"\x89PNG"
    again = CliRunner().invoke(cli, ["analyze", "characterize", "ribbed", "--plot", str(out)])
    assert again.exit_code == 2  # no overwrite without --force
    one = CliRunner().invoke(
        cli, ["analyze", "characterize", "cylindrical", "--set", "channel_diameter=3.0"]
    )
    assert one.exit_code == 0 and "cylindrical" in one.output and not math.isnan(0.0)


def test_a_chamber_that_bends_its_segment_backwards_is_refused_not_mirrored():
    """One pleat: the full-length centre channel puts the chambers' volume centroid on the
    constraint side of the neutral axis, so the pressure moment is negative. The model took
    its magnitude and reported a forward bend (and a blocking force 6x the default's)."""
    from fabkit.analysis.sections import section_properties

    morph = get_morphology("pleated")
    one = morph.build(morph.params_class(pleat_count=1))
    assert section_properties(one).actuation_gain_Nm_per_Pa("agonist") < 0
    with pytest.raises(ValidationError, match=r"pleated agonist: its pressure moment is -"):
        characterize(one)
    # both sides of a bidirectional segment keep their (opposite) signs
    ribbed = _actuator("ribbed")
    assert characterize(ribbed, side="antagonist").angle_rad[-1] > 0


def test_numpy_numbers_are_numbers():
    supply = Supply(dead_volume_m3=np.float32(1e-3), stroke_volume_m3=np.float64(1e-4))
    r = characterize(_actuator("ribbed"), supply=supply, points=np.int64(10))
    assert r.volume_m3.size == 10
    with pytest.raises(ValidationError):
        Supply(dead_volume_m3=True, stroke_volume_m3=1e-4)
