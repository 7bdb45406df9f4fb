"""SoFi's MuJoCo model: buoyancy, the tail chain from the analysis, MJCF round trip."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fabkit.control.fish.model import FIN_COEFS, PLATE_CN, build_model, tail_chain
from fabkit.errors import ValidationError


@pytest.fixture(scope="module")
def fm():
    return build_model()


def test_neutral_at_rest(fm):
    assert abs(fm.net_force_at_rest()[2]) < 1e-9
    m = fm.model
    assert float(np.sum(m.body_mass)) == pytest.approx(fm.fish.mass_kg, rel=1e-9)
    d = fm.new_data()
    z0 = d.qpos[2]
    mujoco.mj_step(m, d, nstep=1000)  # 2 s at rest
    assert abs(d.qpos[2] - z0) < 1e-3
    assert np.linalg.norm(d.qvel[:3]) < 1e-3


def test_buoyancy_acts_at_the_centre_of_buoyancy(fm):
    m, d = fm.model, fm.new_data()
    w = m.body_mass * 9.81
    cob = (w * m.body_gravcomp) @ d.xipos / np.sum(w * m.body_gravcomp)
    com = w @ d.xipos / np.sum(w)
    assert cob[0] == pytest.approx(com[0], abs=1e-3)  # trimmed
    assert cob[2] > com[2]  # righting moment
    # a tilted fish rights itself
    d.qpos[3:7] = [np.cos(0.1), 0.0, np.sin(0.1), 0.0]  # 0.2 rad pitch
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=1500)
    assert abs(2 * np.arcsin(d.qpos[5])) < 0.2


def test_tail_chain_from_the_sections(fm):
    chain = fm.chain
    k = chain.stiffness
    body = [s for s in chain.segments if not s.fin]
    fin = [s for s in chain.segments if s.fin]
    assert body and fin
    assert np.all(np.diff(k) < 0)  # the tail tapers: each hinge softer than the one before
    g = chain.gains
    assert all(s.gain_m3_per_rad > 0 for s in body) and g[-1] == 0.0  # no chamber in the fin
    assert np.all(np.diff(g) <= 0)  # the chambers taper with the body
    tau = chain.damping_time_s
    assert all(s.damping_Nms_per_rad == pytest.approx(tau * s.stiffness_Nm_per_rad) for s in body)
    total = chain.root_mass_kg + sum(s.mass_kg for s in chain.segments)
    assert total == pytest.approx(fm.fish.tail_mass_properties.mass_kg, rel=1e-9)
    assert chain.chamber_compliance_m3_per_pa > 0
    # more hinges, same tail: the series compliance adds up to the same total
    fine = tail_chain(fm.fish, 12)
    assert np.sum(1 / fine.stiffness) == pytest.approx(np.sum(1 / k), rel=0.02)


def test_hinge_count_is_validated(fm):
    with pytest.raises(ValidationError, match="hinges"):
        tail_chain(fm.fish, 1)


def test_mjcf_round_trip(fm):
    xml = fm.to_xml()
    again = mujoco.MjModel.from_xml_string(xml)
    assert again.nbody == fm.model.nbody and again.njnt == fm.model.njnt
    assert again.opt.density == pytest.approx(1025.0)
    assert again.opt.viscosity == pytest.approx(1.08e-3)
    assert np.allclose(again.jnt_stiffness, fm.model.jnt_stiffness)
    assert np.allclose(again.body_gravcomp, fm.model.body_gravcomp)


def test_mujoco_plate_force_convention():
    """FIN_COEFS assume MuJoCo's blunt drag and Kutta lift carry no 1/2: F = C rho A v^2."""
    s = mujoco.MjSpec()
    s.option.density, s.option.viscosity = 1000.0, 0.0
    b = s.worldbody.add_body(name="plate")
    b.add_freejoint()
    g = b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.0005, 0.05], mass=0.01)
    g.fluid_ellipsoid = 1.0
    g.fluid_coefs = [1.0, 0.0, 0.0, 0.0, 0.0]
    m = s.compile()
    d = mujoco.MjData(m)
    d.qvel[:3] = [0.0, 1.0, 0.0]
    mujoco.mj_forward(m, d)
    area = np.pi * 0.05 * 0.05  # the box's ellipse, face on
    assert -d.qfrc_fluid[1] == pytest.approx(1000.0 * area, rel=1e-3)
    assert FIN_COEFS[0] == pytest.approx(PLATE_CN / 2) and FIN_COEFS[3] == FIN_COEFS[0]


def test_timestep_converged(fm):
    from fabkit.control.fish.swim import Command, swim

    fine = build_model(fm.fish, timestep_s=0.001)
    a = swim(Command(3, "medium"), 3.0, fish_model=fm)
    b = swim(Command(3, "medium"), 3.0, fish_model=fine)
    amp = lambda t: np.ptp(t.tail_angle[t.t > 1.5]) / 2  # noqa: E731
    assert amp(a) == pytest.approx(amp(b), rel=0.05)
    assert np.linalg.norm(a.position[-1] - b.position[-1]) < 0.02
