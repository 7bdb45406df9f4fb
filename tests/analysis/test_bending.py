"""Tests of the bending model of a pressurised segment (analysis/bending.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fabkit.actuators import get_morphology
from fabkit.analysis.bending import (
    bending_curve,
    chamber_model,
    hydraulic_diameter,
    lumen_mechanics,
)
from fabkit.analysis.channel import deform_channels
from fabkit.analysis.fem import BeamModel, bend
from fabkit.analysis.hyperelastic import strain_lookup
from fabkit.analysis.sections import section_properties
from fabkit.analysis.thick_tube import inflate_thick_tube
from fabkit.errors import ValidationError

MORPHS = ("ribbed", "cylindrical", "pleated")


def _actuator(name, **kw):
    m = get_morphology(name)
    return m.build(m.params_class(**kw))


@pytest.fixture(scope="module")
def models():
    return {name: chamber_model(_actuator(name)) for name in MORPHS}


def test_hydraulic_diameter_limits():
    assert hydraulic_diameter(2.0, 2.0) == pytest.approx(2.0)  # square: side
    assert hydraulic_diameter(1.0, 1e6) == pytest.approx(2.0, rel=1e-5)  # slit: 2 x gap


@pytest.mark.parametrize("name", MORPHS)
def test_model_reads_the_generated_geometry(models, name):
    act = _actuator(name)
    m, s = models[name], section_properties(act)
    assert m.gain_Nm_per_Pa == pytest.approx(abs(s.actuation_gain_Nm_per_Pa("agonist")))
    assert m.EI_Nm2 == pytest.approx(s.equivalent_EI_Nm2)
    assert m.chamber_volume_m3 == pytest.approx(act.chamber_volume_ml["agonist"] * 1e-6)
    # a changed design changes the model (no hand-typed numbers)
    other = chamber_model(_actuator(name, min_wall=0.6, length=m.length_m * 1e3 + 10.0))
    assert other.length_m > m.length_m


def test_cylindrical_tube_is_the_channel(models):
    m = models["cylindrical"]
    assert m.tube_diameter_m == pytest.approx(2.8e-3)
    # the free outer wall: stadium end radius 9.8 mm about y = 6.95 mm, channel at 11.5 mm
    assert m.tube_wall_m == pytest.approx((9.8 - (11.5 - 6.95) - 1.4) * 1e-3)
    assert m.tube_along_axis and m.chamber_depth_m == pytest.approx(2.8e-3)
    # the rest lumen terms reproduce the rest gain, and the chamber span is the 40 mm channel
    assert m.end_wall_area_m2 * m.lever_arm_m == pytest.approx(m.gain_Nm_per_Pa)
    assert m.chamber_span_m == pytest.approx(40e-3, abs=0.5e-3)


def test_lumen_law_end_wall_and_lever():
    """A_end = A_0 r^k (k = 2 along the axis, 1 across), e = e_0 + (d_u/2)(r - 1) - delta."""
    for name, k in (("cylindrical", 2), ("ribbed", 1), ("pleated", 1)):
        m = chamber_model(_actuator(name))
        h0, t0 = m.tube_diameter_m, m.tube_wall_m
        r = np.array([1.0, 1.5, 3.0])
        lum = lumen_mechanics(m, r * h0, t0 / r)
        np.testing.assert_allclose(lum.end_wall_area_m2, m.end_wall_area_m2 * r**k)
        assert lum.gain_Nm_per_Pa[0] == pytest.approx(m.gain_Nm_per_Pa)
        assert lum.EI_Nm2[0] == pytest.approx(m.actuation_EI_Nm2)
        assert lum.span_compliance_scale[0] == pytest.approx(1.0)
        shift = m.chamber_depth_m / 2 * (r - 1)
        if k == 1:  # slot and pocket walls add no ring stiffness
            np.testing.assert_allclose(lum.lever_arm_m, m.lever_arm_m + shift)
            np.testing.assert_allclose(lum.EI_Nm2, m.actuation_EI_Nm2)
        else:
            assert np.all(np.diff(lum.EI_Nm2) > 0) and np.all(np.diff(lum.lever_arm_m) > 0)
            assert np.all(lum.lever_arm_m <= m.lever_arm_m + shift + 1e-15)


def test_ring_stiffening_by_hand():
    """EI_c(p) = EI_c + E_w dJ - EA_c delta^2 for the cylindrical ring, in series outside."""
    m = chamber_model(_actuator("cylindrical"))
    h0, t0 = m.tube_diameter_m, m.tube_wall_m
    h = 2.0 * h0
    t = (-h + math.sqrt(h * h + 4 * t0 * (h0 + t0))) / 2  # wall area pi t (h + t) conserved
    a_w = math.pi * t0 * (h0 + t0)
    y0, y1 = m.lever_arm_m, m.lever_arm_m + (h - h0) / 2
    # the annulus' own second moment pi (b^4 - a^4) / 4 = A_w (a^2 + b^2) / 4
    ring = math.pi * ((h / 2 + t) ** 4 - (h / 2) ** 4) / 4
    ring0 = math.pi * ((h0 / 2 + t0) ** 4 - (h0 / 2) ** 4) / 4
    dj = a_w * (y1**2 - y0**2) + ring - ring0
    delta = m.wall_modulus_pa * a_w * (y1 - y0) / m.chamber_EA_N
    ei_c = m.chamber_EI_Nm2 + m.wall_modulus_pa * dj - m.chamber_EA_N * delta**2
    L, lc = m.length_m, m.chamber_span_m
    ei = L * ei_c / lc  # the span's rotation M L_c / EI_c(p), written as M L / EI
    lum = lumen_mechanics(m, np.array([h]), np.array([t]))
    assert lum.EI_Nm2[0] == pytest.approx(ei)
    assert lum.lever_arm_m[0] == pytest.approx(y1 - delta)


@pytest.mark.parametrize("name", MORPHS)
def test_curve_invariants(models, name):
    m = models[name]
    c = bending_curve(m, 2e5)
    assert c.pressure_pa[0] == 0.0 and c.areal_stretch[0] == 1.0
    assert np.all(np.diff(c.pressure_pa) > 0)
    assert np.all(np.diff(c.chamber_volume_m3) > 0)
    assert np.all(c.blocked_chamber_volume_m3 <= c.chamber_volume_m3 + 1e-18)
    # exact follower-moment arc with the current EI, and the linear blocked beam
    np.testing.assert_allclose(c.angle_rad, c.moment_Nm * m.length_m / c.EI_Nm2, rtol=1e-5)
    scale = m.actuation_EI_Nm2 / c.EI_Nm2  # the span's compliance over its rest value
    np.testing.assert_allclose(
        c.blocking_force_n, m.blocking_force_per_moment(scale) * c.moment_Nm, rtol=1e-12
    )
    # the moment is p times the CURRENT lumen's gain: never below the rest law, equal at p -> 0
    # (the last row is interpolated onto the limit: the product holds there to second order)
    law = c.pressure_pa * c.end_wall_area_m2 * c.lever_arm_m
    np.testing.assert_allclose(c.moment_Nm[:-1], law[:-1])
    assert c.moment_Nm[-1] == pytest.approx(law[-1], rel=1e-3)
    assert np.all(c.moment_Nm >= m.gain_Nm_per_Pa * c.pressure_pa * (1 - 1e-12))
    assert c.moment_Nm[1] / c.pressure_pa[1] == pytest.approx(m.gain_Nm_per_Pa, rel=0.02)
    assert np.all(c.EI_Nm2 >= m.actuation_EI_Nm2 * (1 - 1e-12))
    assert np.all(np.diff(c.angle_rad) > 0)
    assert c.stopped in {"p_max", "max_angle", "instability", "rupture", "strain_limit"}


@pytest.mark.parametrize("name", MORPHS)
def test_bending_volume_is_the_work_conjugate_of_the_moment(models, name):
    """p dV_bend = M dtheta: the fluid work into bending equals the bending work."""
    m = models[name]
    c = bending_curve(m, 2e4)
    bend_volume = c.chamber_volume_m3 - m.chamber_volume_m3 * c.areal_stretch
    work_fluid = np.trapezoid(c.pressure_pa, bend_volume)
    work_beam = np.trapezoid(c.moment_Nm, c.angle_rad)
    assert work_fluid == pytest.approx(work_beam, rel=1e-9)
    if not m.tube_along_axis:  # constant EI: the stored bending energy EI theta^2 / (2 L)
        ei = m.actuation_EI_Nm2
        assert work_beam == pytest.approx(ei * c.angle_rad[-1] ** 2 / (2 * m.length_m))


def test_wall_ballooning_is_the_thick_tube(models):
    """The chamber's areal stretch is the exact thick-walled tube's, not Algorithm 3.1's thin
    wall: at t/r ~ 2.75 the thin wall underestimates the lumen's growth (its mid-wall stretch
    is far below the inner surface's)."""
    m = models["cylindrical"]
    c = bending_curve(m, 1e4, steps=200)
    lookup = strain_lookup(m.material)
    ref = inflate_thick_tube(m.tube_diameter_m, m.tube_wall_m, lookup, 1e4, steps=200)
    np.testing.assert_allclose(c.areal_stretch, ref.area_m2 / ref.area_m2[0])
    thin = deform_channels(m.tube_diameter_m, m.tube_wall_m, lookup, 1e4, steps=200)[0]
    assert c.areal_stretch[-1] > thin.area_m2[-1] / thin.area_m2[0]


def test_grid_converged(models):
    m = models["cylindrical"]
    a = bending_curve(m, 1.5e4)
    b = bending_curve(m, 1.5e4, steps=1600)
    assert b.chamber_volume_m3[-1] == pytest.approx(a.chamber_volume_m3[-1], rel=1.5e-2)


def test_limits(models):
    m = models["ribbed"]
    c = bending_curve(m, 1e6, max_angle_rad=0.05)
    assert c.stopped == "max_angle"
    assert c.angle_rad[-1] == pytest.approx(0.05)
    c = bending_curve(m, 1e6, max_angle_rad=math.inf)
    assert c.stopped == "strain_limit"
    assert c.hoop_strain[-1] == pytest.approx(strain_lookup(m.material).model.max_strain)
    with pytest.raises(ValidationError):
        bending_curve(m, -1.0)


def test_unknown_side_and_morphology():
    with pytest.raises(ValidationError, match="side"):
        chamber_model(_actuator("pleated"), side="antagonist")


def test_blocking_force_matches_the_large_deflection_beam(models):
    """The linear plate force 3M/(2L) against the Exudyn beam with the tip on the plate."""
    act = _actuator("pleated")
    beam = BeamModel.from_sections(section_properties(act), 16)
    m = models["pleated"]
    c = bending_curve(m, 2e3, steps=20)  # small load: the linear regime
    # the FEM's own law is the rest gain; give it the curve's (ballooned-lumen) moment
    fem = bend(beam, c.pressure_pa[-1:], blocking=True, moments_Nm=c.moment_Nm[-1:])
    assert fem.blocking_force_N[0] == pytest.approx(
        c.blocking_force_n[-1], rel=0.05
    )  # EI varies along pleats: ~4 %
    # and the free arc angle: exact for a follower moment
    free = bend(beam, c.pressure_pa[-1:], moments_Nm=c.moment_Nm[-1:])
    assert free.angle_rad[0] == pytest.approx(c.angle_rad[-1], rel=0.02)
    assert math.isfinite(fem.blocking_force_N[0])


def test_blocking_of_a_uniform_beam_loaded_over_its_length(models):
    """Classical clamped beam, tip moment and plate force: F = 3M/(2L), the tip turns by 1/4."""
    L, ei = 0.05, 2e-3
    m = dataclasses.replace(
        models["pleated"],
        length_m=L,
        chamber_span_m=L,
        chamber_EI_Nm2=ei,
        tip_deflection_per_moment_m_per_Nm=L**2 / (2 * ei),
        tip_compliance_in_span_m_per_N=L**3 / (3 * ei),
        tip_compliance_outside_m_per_N=0.0,
    )
    assert m.blocking_force_per_moment(1.0) == pytest.approx(1.5 / L)
    assert m.blocked_rotation_ratio(1.0) == pytest.approx(0.25)
    # a stiffer span (c < 1) with nothing outside it: the same force per moment
    assert m.blocking_force_per_moment(0.5) == pytest.approx(1.5 / L)


def test_moment_acts_over_the_chamber_span(models):
    """The cylindrical channel (40 mm of the 61 mm body, from the base end) bends only its span:
    the free angle per pressure is G L_c / EI_c, below G L / EI of a moment over the length; the
    pleats span the whole segment."""
    cyl, ple = models["cylindrical"], models["pleated"]
    assert cyl.chamber_span_m < 0.7 * cyl.length_m
    slope_span = cyl.gain_Nm_per_Pa * cyl.chamber_span_m / cyl.chamber_EI_Nm2
    assert cyl.angle_per_pressure_rad_per_Pa == pytest.approx(slope_span)
    assert cyl.angle_per_pressure_rad_per_Pa < cyl.gain_Nm_per_Pa * cyl.length_m / cyl.EI_Nm2
    assert ple.chamber_span_m == pytest.approx(ple.length_m)
    assert ple.actuation_EI_Nm2 == pytest.approx(ple.EI_Nm2)
    # a span near the clamp holds the tip less than a moment over the whole length would
    f_cyl = cyl.blocking_force_per_moment(1.0) * cyl.length_m
    assert 0.5 < f_cyl < 1.5
    assert 0.0 < cyl.blocked_rotation_ratio(1.0) < 1.0


def test_span_moment_matches_the_fem_beam(models):
    """The cylindrical channel's couple over its span in the Exudyn beam: the free tip angle is
    M L_c / EI_c and the plate force M a_M / a_FF (small load, 32 elements)."""
    act = _actuator("cylindrical")
    beam = BeamModel.from_sections(section_properties(act), 32)
    m = models["cylindrical"]
    assert beam.moment_elements is not None and beam.moment_elements[1] < beam.elements
    moment = np.array([1e-4])
    free = bend(beam, np.zeros(1), moments_Nm=moment)
    # nodes at the span's ends: the span model's angle, to the small-load nonlinearity
    assert free.angle_rad[0] == pytest.approx(
        moment[0] * m.chamber_span_m / m.chamber_EI_Nm2, rel=1e-3
    )
    blocked = bend(beam, np.zeros(1), blocking=True, moments_Nm=moment)
    assert blocked.blocking_force_N[0] == pytest.approx(
        m.blocking_force_per_moment(1.0) * moment[0], rel=0.03
    )


@pytest.mark.parametrize("name", MORPHS)
def test_angle_per_plate_force_is_set_by_the_beam_alone(models, name):
    """theta / F at one pressure (free angle over blocked plate force) is
    (L_c / EI_c) c (a_out + a_in c) / (a_M c): the moment cancels, so no pressure law can
    change it, only the stiffening c(p) (ribs and pleats have none). This is why the thesis'
    'cylindrical bends least AND blocks hardest at equal energy' asks for F_cyl / F_rib inside
    a narrow window (test_characterize)."""
    model = models[name]
    curve = bending_curve(model, 200e3, max_angle_rad=math.inf)
    # span compliance relative to rest, from the curve's actuation stiffness EI = L EI_c / L_c
    c = model.chamber_EI_Nm2 * model.length_m / (curve.EI_Nm2 * model.chamber_span_m)
    expected = (
        model.chamber_span_m
        / model.chamber_EI_Nm2
        * (model.tip_compliance_outside_m_per_N + model.tip_compliance_in_span_m_per_N * c)
        / model.tip_deflection_per_moment_m_per_Nm
    )
    ratio = curve.angle_rad[1:] / curve.blocking_force_n[1:]
    np.testing.assert_allclose(ratio, expected[1:], rtol=1e-9)
    if not model.tube_along_axis:
        assert np.ptp(ratio) < 1e-9 * ratio[0]  # no stiffening: one number
