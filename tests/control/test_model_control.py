"""Model-based controllers of thesis chapter 6 (6.29, 6.35-6.38, Algorithm 6.1) and the SIMC
PID benchmark (7.3), on the PCC model plant and the MuJoCo 60-hinge chain (7.2.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabkit.control.dynamics import AugmentedModel
from fabkit.control.model_control import (
    SINE_AMPLITUDE_RAD,
    CartesianImpedanceController,
    ContactInfo,
    ContactPlanner,
    CurvatureController,
    Fopdt,
    ModelPlant,
    SimcPid,
    cartesian_coriolis,
    cartesian_inertia,
    contact_plan,
    dynamically_consistent_pinv,
    fit_fopdt,
    identify_fopdt,
    l2_error,
    run_tracking,
    simc_gains,
    sine_reference,
    wall_targets,
)
from fabkit.control.pcc import forward_kinematics
from fabkit.errors import SolverError, ValidationError

N = 6
L = 0.175  # 7.2.1.1
MASS = 0.13  # 10 links x 13 g
K_ID, D_ID = 0.5, 2.0  # the identified segment impedance (7.2.1.2)
#: The thesis' SIMC proportional gains (7.4) [N m/rad]; used only to infer the closed-loop
#: time constant tau_c the thesis' designer chose (SIMC leaves it free when the delay is 0).
THESIS_KP = np.array([7.2, 3.6, 9.3, 11.2, 9.0, 7.2])


@pytest.fixture(scope="module")
def model() -> AugmentedModel:
    return AugmentedModel(np.full(N, L), np.full(N, MASS), K_ID, D_ID, base_angle=-np.pi / 2)


def test_l2_error_of_a_constant_offset():
    t = np.linspace(0, 2, 201)
    q = np.zeros((201, 3))
    assert l2_error(t, q + 0.1, q) == pytest.approx(0.1 * math.sqrt(3))


def test_curvature_controller_with_a_perfect_model(model):
    """Started on the reference, (6.30) keeps e = 0; only the zero-order hold and the first-
    order integrator leave an error, and it is far below the quasi-static feedforward's."""
    omega, dt = 3.0, 0.005
    ref = sine_reference(N, omega)
    q0, dq0, _ = ref(0.0)
    errors = {}
    for dynamic in (True, False):
        plant = ModelPlant(model)
        plant.reset(q0, dq0)
        run = run_tracking(plant, CurvatureController(model, dynamic_terms=dynamic), ref, 2.1, dt)
        errors[dynamic] = run.l2
    assert errors[True] < 0.01  # rad; measured 5e-3 (halves with dt)
    assert errors[True] < 0.05 * errors[False]


def test_dynamically_consistent_pinv(model):
    rng = np.random.default_rng(3)
    q, dq = rng.uniform(-0.8, 0.8, N), rng.uniform(-1, 1, N)
    J, B, C = model.J(q), model.B(q), model.C(q, dq)
    jb = dynamically_consistent_pinv(J, B)
    lam = cartesian_inertia(J, B)
    np.testing.assert_allclose(J @ jb, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(jb.T @ J.T, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(B @ jb, J.T @ lam, rtol=1e-8, atol=1e-10)  # B J_B^+ = J^T Lambda
    # the Lambda-weighted (kinetic-energy) minimum-norm solution of J dq = v
    v = rng.normal(size=2)
    best = jb @ v
    null = np.eye(N) - jb @ J
    for _ in range(20):
        other = best + null @ rng.normal(size=N)
        assert other @ B @ other >= best @ B @ best - 1e-12
    assert best @ B @ best == pytest.approx(v @ lam @ v)
    jdot = rng.normal(size=(2, N))
    np.testing.assert_allclose(
        cartesian_coriolis(J, B, C, jdot), jb.T @ C - lam @ jdot, rtol=1e-8, atol=1e-10
    )


def test_cartesian_impedance_reaches_a_free_space_target(model):
    q_goal = np.full(N, 0.25)
    target = forward_kinematics(q_goal, model.lengths, model.base_angle)[-1, :2]
    ctrl = CartesianImpedanceController(model, 3.0, 3.0)  # K_C = D_C = diag(3, 3) (7.2.1.5)
    plant = ModelPlant(model)
    plant.reset(np.full(N, -0.1))  # bent: at q = 0 the tip Jacobian has rank 1
    start = plant.tip()
    dt = 0.01
    for _ in range(1500):
        plant.step(ctrl(plant.q(), plant.dq(), target, dt), dt)
    assert np.linalg.norm(plant.tip() - target) < 0.01
    assert np.linalg.norm(start - target) > 0.2  # a real move, not a start on the target


def test_contact_plan_along_the_wall():
    """Algorithm 6.1 with 7.2.1.5's wall at x = 0.4 m, x0 = [1, -0.5], delta_ct = 0.5 m."""
    targets = wall_targets([0.4, -0.8], [0.4, -0.2], 30)
    assert targets.shape == (30, 2)
    np.testing.assert_allclose(np.diff(targets[:, 1]), 0.6 / 29)
    wall = ContactInfo.from_normal([-1.0, 0.0])  # out of the wall, toward the arm
    assert wall.parallel @ wall.perpendicular == pytest.approx(0.0)
    x0 = np.array([1.0, -0.5])
    for target in targets:
        planner = ContactPlanner(target, x0=x0, delta_ct=0.5, epsilon=1e-3)
        step = planner(np.array([0.0, -1.0]), None)
        assert step.phase == "approach" and np.array_equal(step.x_d, x0)
        step = planner(np.array([0.4, -0.55]), wall)
        assert step.phase == "explore" and not step.done
        np.testing.assert_allclose(step.x_d, [0.9, target[1]])  # x_t - n_perp delta_ct
        # contact lost for a moment: exploration keeps the last directions
        assert planner(np.array([0.39, target[1]]), None).phase == "explore"
        # only the tangential error counts: 2 cm off the wall but level with the target
        assert planner(np.array([0.38, target[1] + 5e-4]), wall).done
    with pytest.raises(Exception, match="phase"):
        contact_plan([0, 0], [0, 0], x0=x0, delta_ct=0.5, epsilon=1e-3, contact=None, phase="x")


def test_fopdt_fit_and_simc_rule():
    t = np.linspace(0.01, 20, 2000)
    true = Fopdt(1.7, 2.5, 0.4)
    y = 0.3 * true.gain * np.where(t > true.delay, 1 - np.exp(-(t - true.delay) / 2.5), 0)
    fit = fit_fopdt(t, y, 0.3)
    assert fit.gain == pytest.approx(1.7, rel=1e-3)
    assert fit.time_constant == pytest.approx(2.5, rel=1e-3)
    assert fit.delay == pytest.approx(0.4, abs=1e-2)
    kp, ki, kd = simc_gains(true, tau_c=0.4)
    assert kp == pytest.approx(2.5 / (1.7 * 0.8))
    assert ki == pytest.approx(kp / min(2.5, 4 * 0.8))
    assert kd == 0.0
    with pytest.raises(Exception, match="tau_c"):
        simc_gains(Fopdt(1.0, 1.0, 0.0), tau_c=0.0)


def test_impedance_controller_names_the_singular_configuration(model):
    ctrl = CartesianImpedanceController(model, 3.0, 3.0)
    with pytest.raises(SolverError, match="singular"):
        ctrl(np.zeros(N), np.zeros(N), [0.3, -0.8])


@pytest.fixture(scope="module")
def mujoco_runs(model):
    mj = pytest.importorskip("fabkit.control.sim.mujoco_arm")
    models = identify_fopdt(mj.MujocoArmPlant, N)
    # tau_c implied by the thesis' own SIMC gains (7.4) on our FOPDT models: Kc = tau/(K tau_c)
    tau_c = float(
        np.median(
            [m.time_constant / (m.gain * kp) for m, kp in zip(models, THESIS_KP, strict=True)]
        )
    )
    out = {"models": models, "tau_c": tau_c}
    for omega, periods in ((0.3, 2), (1.0, 2), (3.0, 2)):
        ref = sine_reference(N, omega)
        duration = periods * 2 * np.pi / omega
        for name, ctrl in (
            ("curvature", CurvatureController(model)),
            ("pid", SimcPid.from_models(models, tau_c)),
        ):
            out[name, omega] = run_tracking(mj.MujocoArmPlant(), ctrl, ref, duration, 0.01).l2
    # (7.7) of the reference itself over whole periods: amplitude sqrt(n / 2)
    out["ref_rms"] = SINE_AMPLITUDE_RAD * math.sqrt(N / 2)
    return out


def test_identified_fopdt_models_on_mujoco(mujoco_runs):
    models = mujoco_runs["models"]
    # the tip segment hardly feels gravity: K -> 1/k = 2 rad/(N m), tau -> d/k = 4 s
    assert models[-1].gain == pytest.approx(1 / K_ID, rel=0.1)
    assert models[-1].time_constant == pytest.approx(D_ID / K_ID, rel=0.1)
    # gravity stiffens the segments nearer the base (the arm hangs along gravity)
    gains = [m.gain for m in models]
    assert gains == sorted(gains)
    assert 0.1 < mujoco_runs["tau_c"] < 1.0


def test_curvature_control_on_mujoco_slow_sine(mujoco_runs):
    # the PCC model's lumped masses against the distributed chain leave a static gravity
    # mismatch, amplified by the soft k = 0.5 N m/rad: measured 0.13 rad vs 0.45 rad rms
    assert mujoco_runs["curvature", 0.3] < 0.4 * mujoco_runs["ref_rms"]


@pytest.mark.parametrize("omega", [1.0, 3.0])
def test_curvature_control_beats_simc_pid(mujoco_runs, omega):
    """Fig. 7-6: the proposed controller beats the SIMC PID for omega >= 1 rad/s."""
    assert mujoco_runs["curvature", omega] < mujoco_runs["pid", omega]


# -- actuation in ticks (7.9) and the kinematic inversion (7.5) ---------------------------------


def test_actuation_map_is_eq_7_9_inside_the_stroke_and_saturates_at_0_and_1000_ticks():
    from fabkit.control.model_control import ActuationMap

    zeta = np.array([2.4e-5, 3.4e-5])  # thesis 7.11, segments 1-2 [N m/tick]
    act = ActuationMap(zeta)  # pre-load at mid-stroke
    tau = np.array([0.005, -0.008])
    pistons = act.pistons(tau)
    np.testing.assert_allclose(pistons[:, 0] - 500.0, tau / zeta)  # l = tau / zeta
    np.testing.assert_allclose(pistons[:, 0] + pistons[:, 1], 1000.0)  # opposed, same amount
    np.testing.assert_allclose(act.torque(tau), tau)
    big = act.torque([1.0, -1.0])
    np.testing.assert_allclose(big, [zeta[0] * 500.0, -zeta[1] * 500.0])
    np.testing.assert_allclose(act.torque_limit_Nm, zeta * 500.0)
    assert np.all(act.pistons([1.0, -1.0]) >= 0) and np.all(act.pistons([1.0, -1.0]) <= 1000)
    # a low pre-load: linear only to the pre-load, the torque limit is still zeta * 500
    low = ActuationMap(zeta, preload_ticks=200.0)
    np.testing.assert_allclose(low.linear_limit_Nm, zeta * 200.0)
    np.testing.assert_allclose(low.torque([1.0, 1.0]), zeta * 500.0)
    assert low.torque([zeta[0] * 300.0, 0.0])[0] == pytest.approx(zeta[0] * 250.0)
    with pytest.raises(ValidationError, match="preload_ticks"):
        ActuationMap(zeta, preload_ticks=1200.0)
    with pytest.raises(ValidationError, match="gains"):
        ActuationMap([2.4e-5, 0.0])


def test_kinematic_inversion_drives_the_model_tip_to_the_target(model):
    from fabkit.control.model_control import KinematicInversion

    q = np.full(N, 0.2)
    inv = KinematicInversion(model, q)
    target = forward_kinematics(np.full(N, 0.3), model.lengths, model.base_angle)[-1, :2]
    for _ in range(400):  # follow q_bar exactly: x converges to x_d at rate 1/s
        inv.update(q, forward_kinematics(q, model.lengths, model.base_angle)[-1, :2], target, 0.02)
        q = inv(0.0)[0]
    tip = forward_kinematics(q, model.lengths, model.base_angle)[-1, :2]
    assert np.linalg.norm(tip - target) < 1e-4


def test_controllers_and_planning_re_export_the_chapter_6_controllers():
    from fabkit.control import controllers, model_control, planning

    for name in (
        "CurvatureController",
        "CartesianImpedanceController",
        "SimcPid",
        "KinematicInversion",
        "ActuationMap",
        "dynamically_consistent_pinv",
    ):
        assert getattr(controllers, name) is getattr(model_control, name)
        assert name in controllers.__all__
    for name in ("contact_plan", "ContactPlanner", "ContactInfo", "PlanStep"):
        assert getattr(planning, name) is getattr(model_control, name)
        assert name in planning.__all__
    assert "plan_whole_arm" in planning.__all__ and "ConfigurationController" in controllers.__all__


def test_impedance_step_matches_the_explicit_formulas_6_35_to_6_38(model):
    q, dq, x_d = np.full(N, 0.15), np.linspace(-0.3, 0.4, N), np.array([0.3, -0.7])
    ctrl = CartesianImpedanceController(model, 3.0, 3.0)
    J, B, C, G = model.J(q), model.B(q), model.C(q, dq), model.G(q)
    jb = dynamically_consistent_pinv(J, B)
    h = 1e-6
    jdot = (model.J(q + h * dq) - model.J(q - h * dq)) / (2 * h)
    eta = cartesian_coriolis(J, B, C, jdot)
    x = forward_kinematics(q, model.lengths, model.base_angle)[-1, :2]
    k, d = model.stiffness, model.damping
    expected = (
        J.T @ (jb.T @ (k * q + d * dq))
        + G
        + J.T @ (eta @ ((np.eye(N) - jb @ J) @ dq))
        + J.T @ (3.0 * (x_d - x) - 3.0 * (J @ dq))
    )
    np.testing.assert_allclose(ctrl(q, dq, x_d), expected, rtol=1e-7, atol=1e-9)


def test_tangential_integral_of_6_6_integrates_only_while_touching(model):
    """6.6: ``I_ct J^T n_par int n_par^T (x_d - x) dt``; off the surface (``touching=False``)
    the accumulated term stays applied, frozen, along the last surface frame."""
    q, dq, x_d = np.full(N, 0.15), np.zeros(N), np.array([0.3, -0.7])
    wall = ContactInfo.from_normal([-1.0, 0.0])
    ki, dt = 3.0, 0.01
    ctrl = CartesianImpedanceController(model, 3.0, 3.0, ki)
    free = CartesianImpedanceController(model, 3.0, 3.0, ki)(q, dq, x_d)  # no integral action
    J = model.J(q)
    x = forward_kinematics(q, model.lengths, model.base_angle)[-1, :2]
    e_par = float(wall.parallel @ (x_d - x))
    ctrl(q, dq, x_d, dt, wall)  # touching by default when a frame is given
    assert ctrl.integral == pytest.approx(e_par * dt)
    for _ in range(3):  # lifted off: frozen, still applied
        tau = ctrl(q, dq, x_d, dt, wall, touching=False)
    assert ctrl.integral == pytest.approx(e_par * dt)
    np.testing.assert_allclose(tau - free, J.T @ (ki * e_par * dt * wall.parallel), atol=1e-12)
    ctrl(q, dq, x_d, dt, wall, touching=True)
    assert ctrl.integral == pytest.approx(2 * e_par * dt)
    np.testing.assert_allclose(ctrl(q, dq, x_d, dt, None, touching=True), free)  # approach
