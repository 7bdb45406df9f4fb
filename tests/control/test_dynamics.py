"""Tests of the augmented dynamic model (thesis 6.2, eq. 6.3-6.18) and the rigid algorithms."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fabkit.control import rigid
from fabkit.control.dynamics import (
    AugmentedModel,
    augmented_map,
    dh_base,
    dh_table,
    map_jacobian,
    map_jacobian_dot,
    reference_gravity,
    reference_inertia,
    reference_mass_positions,
)
from fabkit.control.pcc import forward_kinematics, tip_jacobian
from fabkit.errors import ValidationError

# the thesis' simulated arm (7.2.1.1): six 0.175 m segments of 10 x 13 g, hanging down
N = 6
LENGTHS = np.full(N, 0.175)
MASSES = np.full(N, 0.13)
HANG = -np.pi / 2
FD_STEP = 1e-6  # central differences: truncation ~h^2, rounding ~eps/h -> ~1e-10 abs here


def model(k=0.0, d=0.0, n=N, base_angle=HANG, gravity=(0.0, -9.81)) -> AugmentedModel:
    rng = np.random.default_rng(7)
    lengths = rng.uniform(0.1, 0.2, n)  # unequal segments catch indexing slips
    masses = rng.uniform(0.05, 0.2, n)
    return AugmentedModel(lengths, masses, k, d, gravity=gravity, base_angle=base_angle)


def configurations(n=N, seed=0):
    rng = np.random.default_rng(seed)
    special = [
        np.zeros(n),
        np.full(n, 1e-12),
        np.full(n, -3e-7),
        np.full(n, 2e-2),  # q/2 straddles the series threshold 1e-2
        np.full(n, 2e-2 + 1e-12),
        np.linspace(-np.pi, np.pi, n),
    ]
    return special + [rng.uniform(-2.5, 2.5, n) for _ in range(6)]


def central(f, x, direction, h=FD_STEP):
    return (f(x + h * direction) - f(x - h * direction)) / (2 * h)


# -- the map m(q), eq. 6.3-6.7 ----------------------------------------------------------------


def test_map_is_table_6_1_and_exact_at_zero():
    q = np.array([0.0, 1.0, -2.0])
    lengths = np.array([0.1, 0.2, 0.3])
    xi = augmented_map(q, lengths).reshape(3, 4)
    np.testing.assert_allclose(xi[:, 0], q / 2)
    np.testing.assert_allclose(xi[:, 3], q / 2)
    np.testing.assert_allclose(xi[0, 1:3], [0.05, 0.05])  # straight: d = L/2
    np.testing.assert_allclose(xi[1:, 1], lengths[1:] * np.sin(q[1:] / 2) / q[1:], rtol=1e-15)
    # eq. 6.7's closed form of L_c
    lc = lengths[1:] * (q[1:] * np.cos(q[1:] / 2) - 2 * np.sin(q[1:] / 2)) / (2 * q[1:] ** 2)
    jm = map_jacobian(q, lengths)
    np.testing.assert_allclose(jm[[5, 9], [1, 2]], lc, rtol=1e-13)
    assert jm[1, 0] == 0.0  # L_c -> -q L / 24 -> 0 at q = 0
    np.testing.assert_allclose(jm[[0, 3, 4, 7], [0, 0, 1, 1]], 0.5)


@pytest.mark.parametrize("q", configurations(3))
def test_map_jacobian_and_its_derivative_by_finite_differences(q):
    lengths = np.array([0.1, 0.2, 0.3])
    dq = np.array([0.7, -1.3, 0.4])
    jm = map_jacobian(q, lengths)
    for k in range(3):
        e = np.eye(3)[k]
        np.testing.assert_allclose(
            jm[:, k], central(lambda x: augmented_map(x, lengths), q, e), atol=1e-9
        )
    np.testing.assert_allclose(
        map_jacobian_dot(q, dq, lengths),
        central(lambda x: map_jacobian(x, lengths), q, dq),
        atol=1e-9,
    )


def test_series_branch_is_continuous_at_threshold():
    lengths = np.array([1.0])
    below, above = np.array([2e-2 - 1e-13]), np.array([2e-2 + 1e-13])
    for f in (augmented_map, map_jacobian):
        np.testing.assert_allclose(f(below, lengths), f(above, lengths), rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(
        map_jacobian_dot(below, [1.0], lengths),
        map_jacobian_dot(above, [1.0], lengths),
        rtol=1e-11,
    )


# -- the rigid chain ----------------------------------------------------------------------------


@pytest.mark.parametrize("q", configurations()[::2])
def test_closed_form_chain_equals_dh_product(q):
    m = model()
    table = dh_table(q, m.lengths)
    frames = rigid.dh_frames(
        table["sigma"], table["a"], table["alpha"], table["theta"], table["d"], dh_base(HANG)
    )
    S, _, centres, tip, _, _ = m._chain(q)
    spatial = rigid.motion_subspaces(frames, table["sigma"])
    np.testing.assert_allclose(S, spatial[:, 2:5], atol=1e-14)  # [omega_z, v_x, v_y]
    np.testing.assert_allclose(spatial[:, [0, 1, 5]], 0.0, atol=1e-14)  # nothing out of plane
    # the point mass sits at the frame after each first prismatic joint (Table 6.1)
    np.testing.assert_allclose(centres, frames[2::4, :2, 3], atol=1e-14)
    np.testing.assert_allclose(tip, frames[-1, :2, 3], atol=1e-14)
    np.testing.assert_allclose(frames[:, 2, 3], 0.0, atol=1e-14)  # the chain stays planar
    # the end frames match eq. 6.1 / pcc: position and tangent angle
    fk = forward_kinematics(q, m.lengths, HANG)
    np.testing.assert_allclose(frames[::4, :2, 3], fk[:, :2], atol=1e-14)
    angle = np.arctan2(frames[::4, 1, 0], frames[::4, 0, 0]) - np.pi / 2
    np.testing.assert_allclose(np.cos(angle - fk[:, 2]), 1.0, atol=1e-12)


@pytest.mark.parametrize("q", configurations()[::3])
def test_planar_fast_path_equals_spatial_algorithms_on_the_dh_chain(q):
    m = model()
    S6, inertias = m.spatial_chain(q)
    S, rows, *_ = m._chain(q)
    ic = rigid.composite_inertias(rows)
    g3 = np.r_[m.gravity, 0.0]
    rng = np.random.default_rng(2)
    dxi, ddxi = rng.normal(size=4 * N), rng.normal(size=4 * N)
    np.testing.assert_allclose(rigid.planar_crba(S, ic), rigid.crba(S6, inertias), atol=1e-14)
    np.testing.assert_allclose(
        rigid.planar_coriolis(S, rows, dxi, ic), rigid.coriolis(S6, inertias, dxi), atol=1e-13
    )
    np.testing.assert_allclose(
        rigid.planar_gravity(S, ic, m.gravity), rigid.gravity_torques(S6, inertias, g3), atol=1e-13
    )
    np.testing.assert_allclose(
        rigid.planar_rnea(S, rows, dxi, ddxi, m.gravity),
        rigid.rnea(S6, inertias, dxi, ddxi, g3),
        atol=1e-13,
    )
    np.testing.assert_allclose(rigid.planar_matrix(rows), inertias[:, 2:5, 2:5], atol=1e-15)


# -- B: eq. 6.10, Corollary 1 -------------------------------------------------------------------


@pytest.mark.parametrize("q", configurations())
def test_inertia_symmetric_positive_definite_and_equals_lagrangian_reference(q):
    m = model()
    b = m.B(q)
    np.testing.assert_allclose(b, b.T, atol=1e-17)
    assert np.linalg.eigvalsh(b).min() > 0
    np.testing.assert_allclose(b, reference_inertia(m, q), rtol=1e-12, atol=1e-15)


# -- C: Lemma 1 and the Christoffel symbols ------------------------------------------------------


@pytest.mark.parametrize("q", configurations())
def test_lemma_1_dB_minus_2C_is_skew_symmetric(q):
    m = model()
    dq = np.random.default_rng(3).normal(size=N) * 2
    b_dot = central(m.B, q, dq)
    skewness = b_dot - 2 * m.C(q, dq)
    # B is even in q (mirror symmetry), so dB/dt and C vanish at the straight configuration
    scale = np.abs(m.B(q)).max() * np.abs(dq).max()
    np.testing.assert_allclose(skewness + skewness.T, 0.0, atol=1e-8 * scale)
    if np.abs(q).max() > 0.1:
        assert np.abs(skewness).max() > 1e-3 * scale  # not trivially zero


@pytest.mark.parametrize("q", configurations()[::3])
def test_coriolis_is_made_of_christoffel_symbols_of_B(q):
    m = model(n=4)
    q = q[:4]
    dq = np.array([0.3, -1.1, 0.8, 1.7])
    db = np.stack([central(m.B, q, e) for e in np.eye(4)])  # db[k] = dB/dq_k
    # C_ij = sum_k 1/2 (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) dq_k
    christoffel = 0.5 * (
        np.einsum("kij,k->ij", db, dq)
        + np.einsum("jik,k->ij", db, dq)
        - np.einsum("ijk,k->ij", db, dq)
    )
    np.testing.assert_allclose(m.C(q, dq), christoffel, atol=1e-8)


# -- G, J, forward dynamics ------------------------------------------------------------------


@pytest.mark.parametrize("q", configurations()[::2])
@pytest.mark.parametrize("base_angle", [0.0, HANG, 0.4])
def test_gravity_is_gradient_of_potential(q, base_angle):
    m = model(base_angle=base_angle)

    def potential(x):
        return -m.masses @ (reference_mass_positions(m, x) @ m.gravity)

    grad = np.array([central(potential, q, e) for e in np.eye(N)])
    np.testing.assert_allclose(m.G(q), grad, atol=1e-8)
    np.testing.assert_allclose(m.G(q), reference_gravity(m, q), atol=1e-13)
    np.testing.assert_allclose(m.mass_positions(q), reference_mass_positions(m, q), atol=1e-15)


def test_hanging_arm_at_rest_feels_no_gravity_torque_horizontal_one_does():
    np.testing.assert_allclose(model(base_angle=HANG).G(np.zeros(N)), 0.0, atol=1e-14)
    g = model(base_angle=0.0).G(np.zeros(N))
    assert np.all(g > 0)  # gravity pulls a horizontal arm clockwise, G = dV/dq > 0
    assert np.all(np.diff(g) < 0)  # the base carries the most


@pytest.mark.parametrize("q", configurations()[::2])
def test_tip_jacobian_equals_pcc(q):
    m = model()
    np.testing.assert_allclose(m.J(q), tip_jacobian(q, m.lengths, HANG)[:2], atol=1e-14)

    def tip(x):
        return forward_kinematics(x, m.lengths, HANG)[-1, :2]

    fd = np.column_stack([central(tip, q, e) for e in np.eye(N)])
    np.testing.assert_allclose(m.J(q), fd, atol=1e-8)


@pytest.mark.parametrize("q", configurations()[::3])
def test_forward_dynamics_solves_the_complete_model(q):
    m = model(k=np.linspace(0.3, 0.6, N), d=0.2)
    rng = np.random.default_rng(11)
    dq, tau, f = rng.normal(size=N), rng.normal(size=N), rng.normal(size=2)
    ddq = m.forward_dynamics(q, dq, tau, f)
    lhs = m.B(q) @ ddq + (m.C(q, dq) + np.diag(m.damping)) @ dq + m.G(q) + m.stiffness * q
    np.testing.assert_allclose(lhs, tau + m.J(q).T @ f, atol=1e-11)


def test_static_equilibrium_tau_equals_Kq():
    k = np.linspace(0.5, 1.0, N)
    m = model(k=k, d=0.5, gravity=(0.0, 0.0))
    q_star = np.array([0.4, -0.3, 0.8, 0.0, -1.2, 0.6])
    np.testing.assert_allclose(m.forward_dynamics(q_star, np.zeros(N), k * q_star), 0, atol=1e-12)
    sol = solve_ivp(
        lambda t, y: np.r_[y[N:], m.forward_dynamics(y[:N], y[N:], k * q_star)],
        (0, 2),
        np.r_[q_star, np.zeros(N)],
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_allclose(sol.y[:N, -1], q_star, atol=1e-10)
    # with gravity the holding torque adds G(q*)
    mg = model(k=k, d=0.5)
    hold = k * q_star + mg.G(q_star)
    np.testing.assert_allclose(mg.forward_dynamics(q_star, np.zeros(N), hold), 0, atol=1e-11)


# -- energy (integrated with scipy's DOP853, rtol 1e-11) ------------------------------------
# three segments of the thesis' arm; k of the physical prototype's order (7.2.2.2: 0.04-0.07
# N m/rad) keeps the oscillation slow enough for a tight-tolerance integration in ~1 s


def simulate(m, q0, dq0, duration, samples=201):
    n = m.n
    sol = solve_ivp(
        lambda t, y: np.r_[y[n:], m.forward_dynamics(y[:n], y[n:], np.zeros(n))],
        (0, duration),
        np.r_[q0, dq0],
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        t_eval=np.linspace(0, duration, samples),
    )
    assert sol.success
    return np.array([m.energy(y[:n], y[n:])["total"] for y in sol.y.T]), sol


Q0, DQ0 = np.array([0.9, -0.6, 1.2]), np.array([1.0, 0.0, -2.0])


@pytest.mark.parametrize("k", [0.0, 0.06])
def test_energy_is_conserved_without_damping_and_input(k):
    m = AugmentedModel(LENGTHS[:3], MASSES[:3], k, 0.0, base_angle=HANG)
    energy, sol = simulate(m, Q0, DQ0, 2.0)
    scale = np.ptp([m.energy(y[:3], y[3:])["kinetic"] for y in sol.y.T])
    assert scale > 0.05 * abs(energy[0])  # it really moved: kinetic energy changed a lot
    assert np.abs(energy - energy[0]).max() < 1e-6 * abs(energy[0])


def test_damping_dissipates_energy_monotonically():
    m = AugmentedModel(LENGTHS[:3], MASSES[:3], 0.06, 0.002, base_angle=HANG)
    energy, _ = simulate(m, Q0, DQ0, 2.0)
    assert np.all(np.diff(energy) < 1e-9 * abs(energy[0]))
    assert energy[-1] < energy[0] - 0.05 * abs(energy[0] - energy.min()) - 1e-6


# -- an independent rigid-body library on the same chain ----------------------------------


@pytest.mark.parametrize("q", configurations()[::2])
def test_agrees_with_roboticstoolbox_on_the_rppr_chain(q):
    rtb = pytest.importorskip("roboticstoolbox")
    m = model()
    links = []
    for mass in m.masses:
        links += [
            rtb.RevoluteDH(alpha=np.pi / 2),
            rtb.PrismaticDH(m=mass, r=[0, 0, 0]),
            rtb.PrismaticDH(alpha=-np.pi / 2),
            rtb.RevoluteDH(),
        ]
    robot = rtb.DHRobot(links, base=dh_base(HANG), gravity=[*m.gravity, 0.0])
    dq = np.random.default_rng(5).normal(size=N)
    xi = augmented_map(q, m.lengths)
    jm = map_jacobian(q, m.lengths)
    S, inertias = m.spatial_chain(q)
    np.testing.assert_allclose(rigid.crba(S, inertias), robot.inertia(xi), atol=1e-14)
    np.testing.assert_allclose(
        rigid.coriolis(S, inertias, jm @ dq), robot.coriolis(xi, jm @ dq), atol=1e-13
    )
    np.testing.assert_allclose(
        rigid.gravity_torques(S, inertias, [*m.gravity, 0.0]), robot.gravload(xi), atol=1e-13
    )
    np.testing.assert_allclose(m.B(q), jm.T @ robot.inertia(xi) @ jm, atol=1e-14)
    np.testing.assert_allclose(m.G(q), jm.T @ robot.gravload(xi), atol=1e-13)
    jmd = map_jacobian_dot(q, dq, m.lengths)
    c_rtb = jm.T @ (robot.inertia(xi) @ jmd + robot.coriolis(xi, jm @ dq) @ jm)
    np.testing.assert_allclose(m.C(q, dq), c_rtb, atol=1e-13)
    np.testing.assert_allclose(m.J(q), (robot.jacob0(xi)[:2] @ jm), atol=1e-14)


# -- construction ------------------------------------------------------------------------------


def test_validation_names_the_parameter():
    with pytest.raises(ValidationError, match="masses"):
        AugmentedModel([0.1, 0.1], [0.1, 0.0])
    with pytest.raises(ValidationError, match="lengths"):
        AugmentedModel([0.1, -0.1], 0.1)
    with pytest.raises(ValidationError, match="stiffness"):
        AugmentedModel([0.1, 0.1], 0.1, stiffness=[-1, 1])
    with pytest.raises(ValidationError, match="gravity"):
        AugmentedModel([0.1], 0.1, gravity=(0, 0, -9.81))
    with pytest.raises(ValidationError, match="shape"):
        AugmentedModel([0.1, 0.1], 0.1).B(np.zeros(3))
    with pytest.raises(ValidationError, match="f_ext"):
        AugmentedModel([0.1], 0.1).forward_dynamics([0.0], [0.0], [0.0], [1.0, 2.0, 3.0])


def test_scalars_broadcast_and_impedance_constructor():
    imp = [SimpleNamespace(stiffness_Nm_per_rad=0.5 + i, damping_Nms_per_rad=2.0) for i in range(3)]
    m = AugmentedModel.from_impedance(0.175, 0.13, imp)
    np.testing.assert_array_equal(m.stiffness, [0.5, 1.5, 2.5])
    np.testing.assert_array_equal(m.damping, [2.0] * 3)
    np.testing.assert_array_equal(m.lengths, [0.175] * 3)
    assert m.n == 3


# -- the fused fast path (module docstring) against the 24-joint recursive route --------------


@pytest.mark.parametrize("q", configurations())
def test_fast_path_equals_the_24_joint_recursive_route(q):
    m = model(k=0.3, d=0.1, base_angle=0.4)
    dq = np.random.default_rng(13).normal(size=N)
    fast, chain = m.terms(q, dq), m.chain_terms(q, dq)
    scale = np.abs(chain.B).max()
    np.testing.assert_allclose(fast.B, chain.B, atol=1e-14 * max(scale, 1.0))
    np.testing.assert_allclose(fast.C, chain.C, atol=1e-13)
    np.testing.assert_allclose(fast.G, chain.G, atol=1e-13)
    np.testing.assert_allclose(fast.J, chain.J, atol=1e-14)
    np.testing.assert_allclose(fast.tip, chain.tip, atol=1e-14)
    # the single-term methods are the same numbers; C dq + G equals one RNEA pass
    np.testing.assert_array_equal(m.B(q), fast.B)
    np.testing.assert_array_equal(m.G(q), fast.G)
    np.testing.assert_allclose(fast.C @ dq + fast.G, m.bias_rnea(q, dq), atol=1e-13)


@pytest.mark.parametrize("q", configurations()[::2])
def test_jacobian_rate_is_the_time_derivative_of_J(q):
    m = model()
    dq = np.random.default_rng(17).normal(size=N)
    np.testing.assert_allclose(m.J_dot(q, dq), central(m.J, q, dq), atol=1e-8)
    assert m.terms(q).C is None and m.terms(q).J_dot is None


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(-1.5, 1.5), min_size=4, max_size=4), st.floats(-2.0, 2.0))
def test_agrees_with_pinocchio_on_the_rppr_chain(q, speed):
    """An independent rigid-body library (Pinocchio's CRBA, Coriolis matrix, gravity and
    Jacobian) on the same RPPR chain (four joints per segment), projected by J_m (eq. 6.10)."""
    pytest.importorskip("pinocchio")
    from fabkit.control.dynamics_peers import pinocchio_terms

    model = AugmentedModel([0.2, 0.15, 0.1, 0.12], [0.1, 0.2, 0.05, 0.1], 0.5, 2.0)
    q = np.asarray(q)
    dq = speed * np.linspace(-1.0, 1.0, 4)
    peer = pinocchio_terms(model, q, dq)
    np.testing.assert_allclose(model.B(q), peer["B"](), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.C(q, dq), peer["C"](), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.G(q), peer["G"](), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.J(q), peer["J"](), rtol=1e-9, atol=1e-12)
