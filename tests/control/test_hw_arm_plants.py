"""The simulated arms of the emulated rig: the quasi-static plant and the MuJoCo chain (7.9)."""

from __future__ import annotations

import numpy as np
import pytest

from fabkit.control.controllers import TICKS_FULL_SCALE, from_ticks
from fabkit.control.hw.arm_plants import (
    ARMS,
    LINKS_PER_SEGMENT,
    MujocoArm,
    QuasiStaticArm,
    make_arm,
    mujoco_params,
    piston_torque,
    torque_gain,
)
from fabkit.control.hw.config import PLANTS, RigConfig
from fabkit.control.hw.rig_setup import arm_setup
from fabkit.control.model_control import ActuationMap
from fabkit.control.pcc import forward_kinematics
from fabkit.errors import ValidationError

SETUP = arm_setup(RigConfig())


@pytest.fixture(scope="module")
def mujoco_arm():
    return MujocoArm(SETUP)


def test_the_registry_matches_the_config_choices():
    assert tuple(ARMS) == PLANTS
    with pytest.raises(ValidationError, match=r"plant = 'mujoko'.*did you mean 'mujoco'"):
        make_arm("mujoko", SETUP)


def test_mujoco_chain_is_the_generated_segment():
    p = mujoco_params(SETUP)
    k = SETUP.segment.stiffness_Nm_per_rad
    assert p.n_joints == SETUP.n * LINKS_PER_SEGMENT == 60
    assert p.segment_stiffness_Nm_per_rad == pytest.approx(k, rel=1e-12)
    assert p.segment_damping_Nms_per_rad / k == pytest.approx(SETUP.time_constant_s, rel=1e-12)
    assert p.segment_length_m == SETUP.lengths[0] and p.gravity_m_s2 == 0.0
    assert p.segment_mass_kg == pytest.approx(SETUP.segment_mass_kg, rel=1e-12)
    zeta = torque_gain(SETUP)
    # zeta / k per tick is the quasi-static gain per metre of differential placement
    assert zeta / k == pytest.approx(SETUP.static_gain * SETUP.stroke_m / TICKS_FULL_SCALE)


def test_torque_from_placements_is_the_actuation_map():
    """Placements the map asks for give back the asked torque inside the linear range, and
    the saturated torque (ActuationMap.torque) outside it."""
    amap = ActuationMap(np.array([1e-4, 2e-4, 5e-4]), preload_ticks=500.0)
    rng = np.random.default_rng(1)
    for scale in (0.5, 3.0):  # inside the linear range, then well beyond it
        tau = rng.uniform(-1, 1, 3) * amap.linear_limit_Nm * scale
        np.testing.assert_allclose(piston_torque(amap, amap.pistons(tau)), amap.torque(tau))
    np.testing.assert_array_equal(piston_torque(amap, np.full((3, 2), 500.0)), 0.0)


def test_mujoco_poses_are_the_pcc_arc_at_constant_curvature(mujoco_arm):
    """Segment-end frames read from the MuJoCo links: the PCC forward kinematics (to the
    chain's second-order discretisation error), in the rig's frame (base along +x)."""
    q = np.array([0.3, -0.2, 0.5, 0.1, 0.0, -0.4])
    mujoco_arm.plant.reset_curvature(q)
    poses = mujoco_arm.poses()
    expected = forward_kinematics(q, SETUP.lengths)
    np.testing.assert_allclose(poses[:, 2], expected[:, 2], atol=1e-12)  # orientations exact
    # staggered nodes sit on the arc to O(q^2 l): a small fraction of a millimetre here
    assert np.max(np.abs(poses[:, :2] - expected[:, :2])) < 1e-3 * SETUP.lengths[0]
    mujoco_arm.plant.reset()
    straight = forward_kinematics(np.zeros(6), SETUP.lengths)
    np.testing.assert_allclose(mujoco_arm.poses(), straight, atol=1e-12)


def test_both_arms_settle_to_the_same_small_bend(mujoco_arm):
    """Same static gain at the pre-load: a small differential placement bends both arms
    alike once settled (the MuJoCo arm is linear; the quasi-static one is locally). The
    chain carries the segments' mass, so it swings before it settles (an underdamped mode),
    while the quasi-static plant creeps monotonically."""
    mujoco_arm.plant.reset()
    pre = 0.5 * SETUP.stroke_m
    u = from_ticks(10.0, SETUP.stroke_m)  # 10 ticks
    pistons = np.tile([pre + u, pre - u], (SETUP.n, 1))
    qs = QuasiStaticArm(SETUP)
    trace = []
    for _ in range(500):  # 10 s: the swing has died out
        trace.append(mujoco_arm.step(pistons, 0.02)[-1, 2])
        qs.step(pistons, 0.02)
    expected = SETUP.static_gain * u
    assert max(trace) > 6 * expected  # the tip angle overshoots its final 6 q on the way
    np.testing.assert_allclose(mujoco_arm.q, expected, rtol=1e-4)
    np.testing.assert_allclose(qs.q, expected, rtol=0.02)
    assert np.all(mujoco_arm.tau == pytest.approx(torque_gain(SETUP) * 10.0))
