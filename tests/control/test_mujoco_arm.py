"""The MuJoCo finite element arm of thesis 7.2.1.1 (fabkit.control.sim.mujoco_arm)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.optimize import fsolve

from fabkit.control.sim.mujoco_arm import (
    FemArmParams,
    MujocoArmPlant,
    RepellingSurface,
)
from fabkit.errors import ValidationError

G = 9.81


@pytest.fixture(scope="module")
def plant():
    return MujocoArmPlant()


def test_compiled_model_matches_thesis(plant):
    m = plant.model
    assert m.nbody == 61 and m.njnt == 60 and m.nv == 60
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    np.testing.assert_allclose(m.body_mass[1:], 0.013)
    np.testing.assert_allclose(m.jnt_stiffness, 5.0)
    np.testing.assert_allclose(m.dof_damping, 20.0)
    np.testing.assert_allclose(m.opt.gravity, [0.0, 0.0, -G])
    assert m.ntendon == 6 and m.nu == 6
    np.testing.assert_allclose(m.body_mass.sum(), 6 * 10 * 0.013)


def test_rest_pose_hangs_straight_down_and_stays(plant):
    plant.reset()
    ends = plant.link_ends()
    np.testing.assert_allclose(ends[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(ends[:, 1], -0.0175 * np.arange(1, 61), atol=1e-12)
    np.testing.assert_allclose(plant.tip(), [0.0, -1.05], atol=1e-12)
    plant.step(np.zeros(6), 2.0)
    assert np.max(np.abs(plant.q_fem())) < 1e-12
    np.testing.assert_allclose(plant.tip(), [0.0, -1.05], atol=1e-12)


def test_curvatures_are_hinge_sums_and_tendon_lengths(plant):
    rng = np.random.default_rng(3)
    qf, dqf = rng.normal(0, 0.05, 60), rng.normal(0, 0.1, 60)
    plant.reset(qf, dqf)
    np.testing.assert_allclose(plant.q(), qf.reshape(6, 10).sum(1), atol=1e-14)
    np.testing.assert_allclose(plant.dq(), dqf.reshape(6, 10).sum(1), atol=1e-14)
    np.testing.assert_allclose(plant.data.ten_length, plant.q(), atol=1e-12)
    np.testing.assert_allclose(plant.data.ten_velocity, plant.dq(), atol=1e-12)


def test_segment_torque_equals_internal_torque_pair(plant):
    rng = np.random.default_rng(7)
    tau = rng.normal(0, 1, 6)
    plant.reset(rng.normal(0, 0.05, 60))
    m, d = plant.model, plant.data
    d.ctrl[:] = tau
    d.xfrc_applied[:] = 0.0
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qfrc_actuator, np.repeat(tau, 10), atol=1e-12)
    qacc_motor = d.qacc.copy()
    d.ctrl[:] = 0.0
    d.xfrc_applied[:] = plant.torque_pair_wrenches(tau)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qacc, qacc_motor, rtol=1e-9, atol=1e-9)
    d.xfrc_applied[:] = 0.0


def test_static_curvature_without_gravity_is_series_stiffness():
    """1 N m on segment 3 loads its 10 hinges with 1 N m each: q = 10 * 1 / 5 = 2 rad, i.e. a
    segment stiffness k_joint / 10 = 0.5 N m/rad; the time constant is d/k = 4 s per hinge."""
    p = MujocoArmPlant(FemArmParams(gravity_m_s2=0.0))
    tau = np.zeros(6)
    tau[2] = 1.0
    p.step(tau, 48.0)  # 12 time constants: residual 2 * exp(-12) ~ 1e-5 rad
    expected = np.zeros(6)
    expected[2] = 1.0 / p.params.segment_stiffness_Nm_per_rad
    np.testing.assert_allclose(p.q(), expected, atol=1e-4)
    np.testing.assert_allclose(p.q_fem()[20:30], 0.2, atol=1e-5)
    assert p.params.segment_stiffness_Nm_per_rad == pytest.approx(0.5)
    assert p.params.segment_damping_Nms_per_rad == pytest.approx(2.0)


def _chain_equilibrium(tau_hinge, k=5.0, m=0.013, length=0.0175):
    """Independent static balance of the planar chain: k theta_j + g_j(theta) = tau_j with
    g_j = sum_{i >= j} m g (x_i - x_hinge_j) (CCW-positive hinges, gravity along -y)."""

    def residual(theta):
        phi = -np.pi / 2 + np.cumsum(theta)
        u = np.column_stack([np.cos(phi), np.sin(phi)])
        first = np.array([0.0, -length / 2])
        hinge = np.vstack([first, first + np.cumsum(length * u, 0)])
        mass_x = hinge[:-1, 0] + 0.5 * length * u[:, 0]
        g = np.array([m * G * np.sum(mass_x[j:] - hinge[j, 0]) for j in range(len(theta))])
        return k * theta + g - tau_hinge

    return fsolve(residual, np.zeros(len(tau_hinge)), xtol=1e-13)


def test_static_curvature_under_gravity_matches_chain_balance():
    p = MujocoArmPlant()
    tau = np.zeros(6)
    tau[5] = 1.0
    p.step(tau, 40.0)
    theta = _chain_equilibrium(np.repeat(tau, 10))
    np.testing.assert_allclose(p.q_fem(), theta, atol=2e-4)
    assert 1.0 < p.q()[5] < 2.0  # gravity stiffens the segment beyond 0.5 N m/rad


def test_repelling_field_sigmoid():
    wall = RepellingSurface.wall(0.4)
    far = wall.force([[0.3, -0.5], [-1.0, 0.0]])
    assert np.all(np.abs(far) < 1e-12)
    np.testing.assert_allclose(wall.force([0.4, -0.5]), [-5.0, 0.0])
    np.testing.assert_allclose(wall.force([0.5, 0.0]), [-10.0, 0.0])
    x = np.linspace(0.399, 0.401, 201)
    f = wall.magnitude(np.column_stack([x, np.zeros_like(x)]))
    assert np.all(np.diff(f) > 0) and np.all((f >= 0) & (f <= 10.0))
    np.testing.assert_allclose(wall.magnitude([0.4 + 1e-4, 0.0]), 10.0 / (1.0 + np.exp(-1.0)))
    with pytest.raises(ValidationError):
        RepellingSurface(point=(0.0, 0.0), normal=(0.0, 0.0))


def test_wall_stops_the_tip():
    """The 7.2.1.5 wall at 0.4 m: 1 N m on every segment swings the free tip past x = 0.5 m
    within 1 s; with the field (7.8) it stays within a millimetre of the surface."""
    wall = RepellingSurface.wall(0.4)
    p = MujocoArmPlant(surface=wall)
    free = MujocoArmPlant()
    tau = np.ones(6)
    for plant in (p, free):
        plant.step(tau, 1.0)
    assert free.tip()[0] > 0.45
    assert p.tip()[0] < 0.4 + 1e-3
    f = p.contact_force()
    assert 0.0 < -f[0, 0] < 10.0 and f[0, 1] == 0.0


def test_rejects_bad_inputs(plant):
    with pytest.raises(ValidationError):
        plant.step(np.ones(5), 0.01)
    with pytest.raises(ValidationError):
        plant.step(np.ones(6), 0.0)
    with pytest.raises(ValidationError):
        MujocoArmPlant(contact_points="elbow")
    with pytest.raises(ValidationError):
        FemArmParams(contact_timestep_s=0.1, timestep_s=0.01)


@pytest.mark.parametrize("depth_m", [-3e-4, 0.0, 2e-4, 0.05])
def test_tip_field_fast_path_equals_the_general_wrench(depth_m):
    """The scalar tip path of ``_apply_field`` gives the general path's force and moment."""
    plant = MujocoArmPlant(surface=RepellingSurface.wall(0.4))
    plant.reset_curvature(np.full(6, 0.3))
    tip = plant.tip()
    plant.surface = RepellingSurface.wall(tip[0] + depth_m)  # the tip at the given depth
    mujoco.mj_kinematics(plant.model, plant.data)
    mujoco.mj_comPos(plant.model, plant.data)
    fast = np.zeros_like(plant.data.xfrc_applied)
    plant._apply_field_at_tip(fast)
    pos = plant.data.site_xpos[plant._sites]
    f2 = plant.surface.force(pos[:, [0, 2]])
    f3 = np.column_stack([f2[:, 0], np.zeros(1), f2[:, 1]])
    arm = pos - plant.data.xipos[plant._site_bodies]
    general = np.zeros_like(fast)
    general[plant._site_bodies, :3] = f3
    general[plant._site_bodies, 3:] = np.cross(arm, f3)
    np.testing.assert_allclose(fast, general, rtol=1e-12, atol=1e-15)
    assert abs(fast[plant._site_bodies[0], 0]) > 0.0
