"""Pump drive, yaw bias, dive planes, buoyancy unit and depth PID of SoFi (thesis 4.5-4.11)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fabkit.control.fish.buoyancy import relay_test, step_test, ziegler_nichols
from fabkit.control.fish.dive_planes import DivePlane, plane_angle_rad
from fabkit.control.fish.model import build_model
from fabkit.control.fish.pump import (
    FREQUENCIES_HZ,
    TRAPEZOID_FILL,
    cycle_volume_m3,
    frequency_hz,
    size_pump,
    trapezoid,
)
from fabkit.control.fish.swim import Command, FishSim, swim, trailing_edge_force
from fabkit.errors import ValidationError


@pytest.fixture(scope="module")
def fm():
    return build_model(depth_m=2.0)


@pytest.fixture(scope="module")
def pump(fm):
    return size_pump(fm.chain)


def test_frequencies():
    assert FREQUENCIES_HZ == {1: 0.9, 2: 1.15, 3: 1.4}
    assert frequency_hz("medium") == 1.15
    with pytest.raises(ValidationError):
        frequency_hz("fast")


@given(st.floats(-0.9, 0.9))
def test_trapezoid_area(bias):
    ph = (np.arange(4000) + 0.5) / 4000
    v = trapezoid(ph, bias)
    assert np.mean(v) == pytest.approx(bias * TRAPEZOID_FILL, abs=1e-9)
    assert v[:2000].min() >= 0 and v[2000:].max() <= 0  # reverses each half cycle


def test_symmetric_drive_moves_no_net_volume(pump):
    for f in FREQUENCIES_HZ.values():
        assert abs(cycle_volume_m3(pump, 3, f)) < 1e-15
    assert cycle_volume_m3(pump, 3, 1.15, 0.3) > 0 > cycle_volume_m3(pump, 3, 1.15, -0.3)


def test_pump_sized_by_the_thesis_rule(fm, pump):
    p = pump.params
    stroke = fm.chain.static_volume_m3(math.radians(p.design_amplitude_deg))
    moved = pump.half_cycle_volume_m3(3, p.design_frequency_hz) * p.volumetric_efficiency
    assert moved == pytest.approx(2 * stroke, rel=1e-9)


def test_symmetric_swimming_keeps_the_tail_centred(fm):
    tr = swim(Command(3, "medium"), 8.0, fish_model=fm)
    late = tr.t > 4.0
    assert abs(np.mean(tr.tail_angle[late])) < 0.03
    assert np.ptp(tr.tail_angle[late]) / 2 > 0.1  # it does undulate
    assert tr.speed_m_s() > 0.0 and tr.position[-1][0] > tr.position[0][0]  # forward (+x)
    # symmetric drive, symmetric fish: it swims straight
    assert abs(np.mean(tr.heading[late])) < 0.03
    assert abs(tr.position[-1][1] - tr.position[0][1]) < 0.05 * np.ptp(tr.position[:, 0])


def test_lighthill_mean_thrust_small_amplitude():
    """Cycle mean of the trailing-edge force along the swimming direction = Lighthill's
    m <w dh/dt - w^2 / 2>, w = dh/dt - U dh/dx (x forward), for a travelling wave."""
    m, u_swim, amp, omega, slope, phase = 20.0, 0.2, 0.003, 7.0, 0.01, -1.0
    t = np.linspace(0.0, 2 * np.pi / omega, 2001)[:-1]
    thrust, lighthill = [], []
    for ti in t:
        hdot = amp * omega * np.cos(omega * ti)
        hx = slope * np.sin(omega * ti + phase)
        tangent = np.array([1.0, hx, 0.0]) / np.hypot(1.0, hx)
        normal = np.array([-hx, 1.0, 0.0]) / np.hypot(1.0, hx)
        f = trailing_edge_force(m, np.array([u_swim, hdot, 0.0]), tangent, normal)
        w = hdot - u_swim * hx
        thrust.append(f[0])
        lighthill.append(m * (w * hdot - w * w / 2))
    assert np.mean(thrust) == pytest.approx(np.mean(lighthill), rel=1e-3)
    assert np.mean(thrust) > 0
    # a plate held at a steady angle: R. T. Jones' slender-wing lift m U^2 alpha and induced
    # drag L alpha / 2
    alpha = 0.05
    tangent = np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    normal = np.array([-np.sin(alpha), 0.0, np.cos(alpha)])
    f = trailing_edge_force(m, np.array([u_swim, 0.0, 0.0]), tangent, normal)
    assert f[2] == pytest.approx(m * u_swim**2 * alpha, rel=5e-3)
    assert -f[0] == pytest.approx(f[2] * alpha / 2, rel=5e-3)


def test_trailing_edge_damper_is_lighthills_lateral_force(fm):
    """The implicit damper carries -m u w n: its force equals the formula's normal part."""
    sim = FishSim(fm)
    sim.set_command(Command(3, "medium"))
    sim.advance(3.0)
    d, m = sim.d, sim.m
    mujoco.mj_forward(m, d)  # kinematics of the current state (mj_step leaves them a step old)
    sim._control()
    mujoco.mj_forward(m, d)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sim._tip, vel, 0)
    frame = d.site_xmat[sim._tip].reshape(3, 3)
    f = trailing_edge_force(sim._tip_added_mass, vel[3:], frame[:, 0], frame[:, 1])
    assert d.actuator_force[sim._te] == pytest.approx(f @ frame[:, 1], rel=1e-6, abs=1e-9)


def test_speed_grows_with_thrust(fm):
    speeds = [swim(Command(t, "medium"), 8.0, fish_model=fm).speed_m_s(4.0) for t in (1, 2, 3)]
    assert speeds[0] < speeds[1] < speeds[2]
    assert 0.01 < speeds[2] < 1.0  # order of the thesis' 0.235 m/s


@pytest.mark.parametrize("yaw", [3, -3])
def test_yaw_bias_turns_the_fish(fm, pump, yaw):
    assert np.sign(pump.bias_for(yaw, 3)) == np.sign(yaw)
    tr = swim(Command(3, "medium", yaw=yaw), 10.0, fish_model=fm)
    late = tr.t > 5.0
    baseline = np.mean(tr.tail_angle[late])
    assert np.sign(baseline) == np.sign(yaw)
    assert abs(baseline) == pytest.approx(math.radians(30), abs=math.radians(10))
    radius, rate = tr.turn(5.0)
    assert np.sign(rate) == np.sign(yaw)  # port baseline, port (counter-clockwise) turn
    assert 0.05 < radius < 5.0


def test_dive_plane_coefficients():
    plane = DivePlane(area_m2=0.0028, aspect_ratio=2.3)
    a = np.radians(np.linspace(-60, 60, 121))
    cl, cd = plane.coefficients(a)
    assert np.allclose(cl, -cl[::-1]) and np.allclose(cd, cd[::-1])
    assert cl[60] == 0.0 and np.all(cd > 0)
    assert plane.lift_slope < 2 * math.pi  # finite wing
    assert plane_angle_rad(3) == pytest.approx(math.radians(45))
    assert plane_angle_rad(-2) == pytest.approx(math.radians(-30))
    # flow from ahead and below (positive alpha) lifts; drag is along the flow
    f = plane.force_local(np.array([-0.2, 0.0, 0.05]), 1025.0)
    assert f[2] > 0 and f[0] < 0


def test_dive_planes_pitch_the_path(fm):
    up = swim(Command(3, "medium", pitch=3), 10.0, fish_model=fm).vertical_speed_m_s(5.0)
    down = swim(Command(3, "medium", pitch=-3), 10.0, fish_model=fm).vertical_speed_m_s(5.0)
    assert up > down


def test_bcu_asymmetric_pitches_symmetric_heaves(fm):
    sim = FishSim(fm)
    sim.set_bcu(0.0, 0.01)  # fore module out, aft in: nose up
    sim.advance(4.0)
    assert sim.pitch_rad() < 0  # MuJoCo's pitch about +y: nose up is negative
    assert abs(sim.depth_m() - 2.0) < 0.05
    sim = FishSim(fm)
    sim.set_bcu(0.01)
    sim.advance(4.0)
    assert sim.depth_m() < 2.0 - 0.02  # more buoyant: rises
    assert abs(sim.pitch_rad()) < 0.05


def test_relay_tuned_pid_settles_a_step(fm):
    half = FishSim(fm).bcu.stroke_m / 2
    r = relay_test(FishSim(fm), half, 2.0, duration_s=40.0)
    assert r.period_s > 1.0 and r.ultimate_gain > 0
    gains = ziegler_nichols(r.ultimate_gain, r.period_s)
    trace = step_test(FishSim(fm), gains, [2.2], max_step_s=45.0)
    step = trace.steps[0]
    assert step["settled"], step
    assert 2.0 < step["settling_time_s"] < 40.0  # thesis: 17.8 +- 6.6 s
    assert 0.01 < step["dive_speed_m_s"] < 0.5  # thesis: 0.106 m/s
    assert abs(trace.depth[-1] - 2.2) < 0.02


@given(
    x=st.floats(-50.0, 50.0, allow_nan=False),
    bias=st.floats(-0.5, 0.5),
    alpha=st.floats(-math.pi, math.pi),
)
def test_scalar_fast_paths_equal_the_array_formulas(x, bias, alpha):
    """The simulation calls the drive profile and the plane coefficients with floats, which take
    math-module fast paths; they must be the array formulas' values."""
    assert trapezoid(x, bias) == pytest.approx(float(trapezoid(np.array([x]), bias)[0]), abs=1e-12)
    plane = DivePlane(area_m2=0.0028, aspect_ratio=2.3)
    cl, cd = plane.coefficients(alpha)
    cl_a, cd_a = plane.coefficients(np.array([alpha]))
    assert cl == pytest.approx(float(cl_a[0]), rel=1e-12, abs=1e-15)
    assert cd == pytest.approx(float(cd_a[0]), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("duration", [1e-3, 0.02, 0.0, -1.0, 3601.0])
def test_swim_refuses_a_duration_with_no_recorded_sample(fm, duration):
    """Under one record interval (0.05 s) the trace would be empty (it crashed indexing it)."""
    with pytest.raises(ValidationError, match=r"must be from 0.05 s \(one recorded sample\)"):
        swim(Command(3, "medium"), duration, fish_model=fm)


def test_the_shortest_swim_has_one_sample(fm):
    trace = swim(Command(3, "medium"), 0.05, fish_model=fm)
    assert len(trace.t) == 1
