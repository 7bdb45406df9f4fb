"""Exudyn beam model of a bending segment (fabkit.analysis.fem) against analytic beam results."""

from __future__ import annotations

import itertools
import json
import math
import time

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.actuators import get_morphology
from fabkit.analysis.fem import BeamModel, FemSettings, analyze_fem, bend, step_response
from fabkit.analysis.sections import section_properties
from fabkit.cli.analyze_fem_cmd import fem as fem_cmd
from fabkit.cli.analyze_fem_cmd import parse_pressure_range
from fabkit.errors import ValidationError

L, EI = 0.05, 1.5e-3  # a ribbed-like segment: 5 cm, EI of the default ribbed sections


def beam(elements: int = 16, **kw) -> BeamModel:
    return BeamModel.uniform(L, EI, elements=elements, **kw)


def test_small_tip_moment_gives_linear_angle():
    m = 1e-3 * EI / L
    r = bend(beam(), [0.0], moments_Nm=[m])
    assert r.angle_rad[0] == pytest.approx(m * L / EI, rel=0.01)
    assert r.linear_angle_rad[0] == pytest.approx(m * L / EI)


def test_pure_moment_bends_a_half_circle():
    m = math.pi * EI / L
    r = bend(beam(), [0.0], moments_Nm=[m])
    assert r.angle_rad[0] == pytest.approx(math.pi, rel=0.01)
    radius = L / math.pi  # arc: x = R sin(theta), y = R (1 - cos(theta))
    expect = np.array([radius * math.sin(math.pi), radius * (1 - math.cos(math.pi))])
    assert np.linalg.norm(r.tip_position_m[0] - expect) < 0.01 * L


def test_tip_position_converges_with_elements():
    m = math.pi / 2 * EI / L  # quarter circle
    radius = L / (math.pi / 2)
    expect = np.array([radius, radius])
    errors = []
    for n in (2, 4, 8, 16):
        tip = bend(beam(n), [0.0], moments_Nm=[m]).tip_position_m[0]
        errors.append(np.linalg.norm(tip - expect))
    assert all(b < a for a, b in itertools.pairwise(errors))
    assert errors[-1] < 1e-3 * L


def test_blocking_force_matches_linear_cantilever():
    # tip moment M and plate force F: M L^2 / (2 EI) - F L^3 / (3 EI) = 0  ->  F = 3 M / (2 L)
    m = 1e-3 * EI / L
    r = bend(beam(), [0.0], moments_Nm=[m], blocking=True)
    assert r.blocking_force_N[0] == pytest.approx(3 * m / (2 * L), rel=0.01)
    assert abs(r.blocked_tip_position_m[0][1]) < 1e-12  # on the plate
    # linear: the free tip turns M L / EI, the blocked one a quarter of it
    assert r.angle_rad[0] == pytest.approx(m * L / EI, rel=0.01)
    assert r.blocked_angle_rad[0] == pytest.approx(m * L / EI / 4, rel=0.02)


def test_gravity_and_payload_match_cantilever_formulas():
    mu, g, payload = 0.02, 9.81, 0.01
    # uniform load q = mu g: tip angle q L^3 / (6 EI); tip force P: P L^2 / (2 EI)
    s = FemSettings(gravity_bending=g * 1e-2)
    r = bend(beam(mass_per_length_kg_m=mu), [0.0], s, moments_Nm=[0.0])
    assert r.angle_rad[0] == pytest.approx(mu * g * 1e-2 * L**3 / (6 * EI), rel=0.02)
    s = FemSettings(gravity_bending=g * 1e-2, payload_kg=payload)
    r = bend(beam(), [0.0], s, moments_Nm=[0.0])
    assert r.angle_rad[0] == pytest.approx(payload * g * 1e-2 * L**2 / (2 * EI), rel=0.02)


def test_step_response_settles_to_the_static_angle():
    b = beam(8, mass_per_length_kg_m=0.02, rotary_inertia_kg_m=1e-8)
    m = 0.3 * EI / L
    light = step_response(b, m, FemSettings(elements=8, damping_time_s=5e-4), duration_s=0.6)
    heavy = step_response(b, m, FemSettings(elements=8, damping_time_s=0.05), duration_s=0.6)
    for resp in (light, heavy):
        assert resp.angle_rad[0] == pytest.approx(0.0, abs=1e-9)
        assert resp.angle_rad[-1] == pytest.approx(resp.static_angle_rad, rel=0.01)
        # a damped system released from rest cannot exceed twice its static deflection
        assert resp.angle_rad.max() < 2.0 * resp.static_angle_rad
    assert light.overshoot > 0.1  # lightly damped rings
    assert heavy.overshoot < light.overshoot


def test_one_static_solve_is_fast():
    b = beam()
    t0 = time.perf_counter()
    bend(b, [0.0], moments_Nm=[math.pi * EI / L])
    assert time.perf_counter() - t0 < 0.5


@pytest.fixture(scope="module")
def ribbed():
    m = get_morphology("ribbed")
    return m.build(m.params_class())


def test_beam_from_sections_keeps_the_series_stiffness(ribbed):
    sec = section_properties(ribbed, stations=160)
    b = BeamModel.from_sections(sec, 16)
    assert b.bending_stiffness_Nm2 == pytest.approx(sec.equivalent_EI_Nm2, rel=1e-9)
    assert np.sum(b.mass_per_length_kg_m * b.element_lengths_m) == pytest.approx(sec.mass_kg)
    assert np.sum(b.element_lengths_m) == pytest.approx(sec.length_m)
    with pytest.raises(ValidationError, match="elements"):
        BeamModel.from_sections(sec, 161)


def test_actuator_angle_grows_with_pressure_and_is_linear_when_small(ribbed):
    pressures = [0.0, 1e3, 2e4, 6e4]
    r = analyze_fem(ribbed, pressures)
    assert np.all(np.diff(r.angle_rad) > 0)
    assert r.angle_rad[1] == pytest.approx(r.linear_angle_rad[1], rel=0.02)
    assert r.moment_Nm[2] == pytest.approx(r.actuation_gain_Nm_per_Pa * 2e4)
    blocked = analyze_fem(ribbed, pressures, blocking=True)
    assert np.all(np.diff(blocked.blocking_force_N) > 0)
    assert np.all(blocked.blocked_angle_rad[1:] < r.angle_rad[1:])  # the plate holds it back
    # the free bend is reported unchanged beside the blocked one (--blocking added a column
    # and silently replaced the angle with the blocked tip's)
    np.testing.assert_array_equal(blocked.angle_rad, r.angle_rad)
    np.testing.assert_array_equal(blocked.tip_position_m, r.tip_position_m)


@pytest.mark.parametrize("name", ["ribbed", "cylindrical", "pleated", "fish_tail", "finger"])
def test_pascal_pressures_solve_and_scale_linearly(name):
    """Down to 1 Pa (tip angles ~1e-5 rad, where the Newton residual sits at its round-off
    floor) the solve converges, and angle and plate force are the 1 kPa ones scaled down."""
    m = get_morphology(name)
    actuator = m.build(m.params_class())
    pressures = [1.0, 60.0, 1e3]
    for blocking in (False, True):
        r = analyze_fem(actuator, pressures, blocking=blocking)
        scale = np.asarray(pressures) / 1e3
        np.testing.assert_allclose(r.angle_rad, r.angle_rad[-1] * scale, rtol=2e-3)
        if blocking:
            np.testing.assert_allclose(
                r.blocking_force_N, r.blocking_force_N[-1] * scale, rtol=2e-3
            )
        else:  # the small-deflection reference integrates 1/EI over the moment's span only
            np.testing.assert_allclose(r.angle_rad, r.linear_angle_rad, rtol=1e-3)


def test_parse_pressure_range():
    assert parse_pressure_range("0:60kPa:13") == pytest.approx(np.linspace(0, 6e4, 13))
    assert parse_pressure_range("10:20kPa:3") == pytest.approx([1e4, 1.5e4, 2e4])
    assert parse_pressure_range("30kPa") == [3e4]
    assert parse_pressure_range("-101.325kPa") == [-101325.0]  # a vacuum is the floor
    for bad in ("0:60kPa", "0:60kPa:0", "0:60kg:3", "-600kPa", "nan", "0:inf:3", "0:1kPa:1001"):
        with pytest.raises(ValidationError):
            parse_pressure_range(bad)
    with pytest.raises(ValidationError, match=r"--pressure stop = .inf.: expected a finite"):
        parse_pressure_range("0:inf:3")  # the stop is to blame, not a unit 'inf' on the start
    # bare numbers alone would be pascals (30 gave a 0.03 kPa row): the unit is asked for
    for bare in ("30", "0:60:13"):
        with pytest.raises(ValidationError, match=r"give the unit"):
            parse_pressure_range(bare)
    assert parse_pressure_range("0") == [0.0] and parse_pressure_range("0:30Pa:2") == [0, 30]


def test_cli_json_reports_stiffness_moments_angles_and_forces():
    res = CliRunner().invoke(fem_cmd, ["ribbed", "--pressure", "0:20kPa:3", "--blocking", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["bending_stiffness_Nm2"] > 0
    assert [p["pressure_pa"] for p in data["points"]] == pytest.approx([0, 1e4, 2e4])
    assert all({"moment_Nm", "angle_rad", "blocking_force_N"} <= set(p) for p in data["points"])


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (
            lambda: BeamModel.uniform(0.0, EI, elements=4),
            r"length_m = 0\.0: must be a finite number > 0 \(m\)",
        ),
        (lambda: BeamModel.uniform(-L, EI, elements=4), "length_m"),
        (lambda: BeamModel.uniform(L, EI, elements=0), "elements = 0: must be at least 1"),
        (lambda: BeamModel.uniform(L, EI, elements=2.5), "whole number"),
        (lambda: BeamModel.uniform(L, EI, elements=4, mass_per_length_kg_m=-1.0), "non-negative"),
        (lambda: BeamModel.uniform(L, np.array([1.0, 2.0]), elements=3), "one value"),
        (lambda: bend(beam(), [[1e3, 2e3]]), r"pressures_pa has shape \(1, 2\)"),
        (lambda: step_response(beam(mass_per_length_kg_m=0.1), 1e-4, duration_s=np.inf), "finite"),
        (lambda: step_response(beam(mass_per_length_kg_m=0.1), 1e-4, steps=2.5), "whole number"),
        (lambda: step_response(beam(mass_per_length_kg_m=0.1), [1e-4, 2e-4]), "one finite moment"),
    ],
)
def test_bad_beams_and_loads_are_validation_errors(build, match):
    """Each of these raised ZeroDivisionError, a numpy or Exudyn error, or ran on garbage."""
    with pytest.raises(ValidationError, match=match):
        build()


def test_overshoot_is_measured_on_the_side_the_beam_settles_to():
    b = beam(mass_per_length_kg_m=0.05, rotary_inertia_kg_m=1e-7)
    m = 1e-2 * EI / L
    up, down = step_response(b, m), step_response(b, -m)
    assert up.overshoot == pytest.approx(down.overshoot, rel=1e-6, abs=1e-9)
    assert -1e-3 < up.overshoot < 1.0  # heavily damped: it creeps up to the static angle
    assert step_response(b, 0.0).overshoot == 0.0


def test_station_counts_are_checked_and_numpy_integers_count(ribbed):
    with pytest.raises(ValidationError, match="stations = 0"):
        analyze_fem(ribbed, [1e3], stations=0)  # it ran silently with the default 160
    assert analyze_fem(ribbed, [1e3], stations=np.int64(40)).angle_rad[0] > 0


def test_a_coarse_step_response_follows_the_fine_one():
    """Exudyn's consistent initial accelerations kicked the tip the wrong way on the first
    step (-0.034 rad against +0.010 static at 200 steps); from rest it stays on the fine path."""
    b = BeamModel.uniform(
        0.1, 1e-3, elements=8, mass_per_length_kg_m=0.05, rotary_inertia_kg_m=1e-7
    )
    fine = step_response(b, 1e-4, steps=20000)
    coarse = step_response(b, 1e-4, steps=200)
    on_fine = np.interp(coarse.time_s, fine.time_s, fine.angle_rad)
    assert np.max(np.abs(coarse.angle_rad - on_fine)) < 0.05 * fine.static_angle_rad
    assert coarse.angle_rad.min() > -0.01 * fine.static_angle_rad


def test_a_design_without_chambers_is_refused_by_name():
    """The printed hand has no chamber: the error said ``side = 'agonist'`` instead."""
    m = get_morphology("hand")
    with pytest.raises(ValidationError, match=r"the hand design has no chamber") as err:
        analyze_fem(m.build(m.params_class()), [1e3])
    assert err.value.parameter == "morphology"


@pytest.mark.parametrize("name", ["ribbed", "cylindrical", "pleated"])
def test_the_pressure_couple_acts_over_exactly_the_chamber_span(name):
    """Nodes sit at the span's ends, so the beam's small-load angle per moment is the span's
    L_c / EI_c of analysis.bending at any element count. Rounded out to whole equal elements,
    the default ribbed span was 37.8 mm for 34.5 mm (9 % more angle)."""
    from fabkit.analysis.bending import chamber_model

    m = get_morphology(name)
    act = m.build(m.params_class())
    sec = section_properties(act)
    cm = chamber_model(act)
    for elements in (3, 8, 16, 40):
        b = BeamModel.from_sections(sec, elements)
        assert b.moment_compliance_rad_per_Nm == pytest.approx(
            cm.chamber_span_m / cm.chamber_EI_Nm2, rel=1e-9
        ), elements
        first, stop = b.moment_elements
        x = np.concatenate([[0.0], np.cumsum(b.element_lengths_m)])
        assert x[stop] - x[first] == pytest.approx(cm.chamber_span_m, rel=1e-9)
    res = bend(BeamModel.from_sections(sec, 16), np.array([50.0]))
    assert res.angle_rad[0] == pytest.approx(res.linear_angle_rad[0], rel=1e-3)


def test_a_swept_channel_length_moves_the_angle_smoothly():
    """The cylindrical channel from 37 to 42 mm: the FEM's small-load angle per moment follows
    the span (strictly rising, steps under 3 %); with the span rounded to whole elements it
    stood still from 37 to 40 mm, then jumped 10 %."""
    m = get_morphology("cylindrical")
    per_moment = []
    for length in np.linspace(37.0, 42.0, 11):
        act = m.build(m.params_class(channel_length=float(length)))
        b = BeamModel.from_sections(section_properties(act), 16)
        per_moment.append(b.moment_compliance_rad_per_Nm)
    steps = np.diff(per_moment) / per_moment[:-1]
    assert np.all(steps > 0) and np.all(steps < 0.03)


@given(
    stations=st.integers(2, 200),
    elements=st.integers(1, 60),
    cuts=st.lists(st.floats(0.0, 1.0), max_size=2),
)
@settings(max_examples=80, deadline=None)
def test_element_edges_keep_the_cuts_and_the_count(stations, elements, cuts):
    """Element ends on station-bin edges: increasing, every cut one of them, one element per
    stretch between cuts at least, and as many elements as asked when the bins allow."""
    from fabkit.analysis.fem import _element_edges

    cuts = sorted({int(c * stations) for c in cuts} - {0, stations})
    edges = _element_edges(stations, elements, cuts)
    assert edges[0] == 0 and edges[-1] == stations and np.all(np.diff(edges) > 0)
    assert set(cuts) <= set(edges.tolist())
    want = min(max(elements, len(cuts) + 1), stations)
    assert edges.size - 1 == want
