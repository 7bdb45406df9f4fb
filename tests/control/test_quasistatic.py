"""Quasi-static plant: static map, symmetry, supply round trip, lag and stick-slip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabkit.analysis.characterize import Supply, supplied_volume
from fabkit.control.sim.quasistatic import QuasiStaticArmPlant, QuasiStaticParams, SegmentModel
from fabkit.errors import ValidationError

# a ribbed-like segment (numbers of the generated default ribbed segment, rounded; the
# from_actuator test checks the real extraction)
SEG = SegmentModel(0.0378, 1.5e-3, 4.14e-7, 4.14e-7, 1.03e-6, 1.03e-6)


def pistons(plant, u, x0=None):
    x0 = plant.stroke_m / 2 if x0 is None else x0
    u = np.broadcast_to(np.asarray(u, float), (plant.n,))
    return np.stack([x0 + u, x0 - u], axis=1)


def test_from_actuator_reads_both_sides():
    from fabkit.actuators import get_morphology

    m = get_morphology("ribbed")
    seg = SegmentModel.from_actuator(m.build(m.params_class()))
    assert seg.gain_agonist_Nm_per_Pa == pytest.approx(seg.gain_antagonist_Nm_per_Pa, rel=1e-6)
    assert seg.EI_Nm2 > 0 and seg.volume_agonist_m3 > 0
    assert seg.length_m == pytest.approx(0.0378, rel=1e-3)


def test_zero_displacement_gives_zero_curvature():
    plant = QuasiStaticArmPlant([SEG] * 6)
    for x0 in (0.0, 0.01, plant.stroke_m / 2):
        assert np.allclose(plant.equilibrium(pistons(plant, 0.0, x0)), 0.0, atol=1e-15)
    for _ in range(100):
        q = plant.step(pistons(plant, 0.0), 1e-3)
    assert np.allclose(q, 0.0, atol=1e-15)


def test_pressure_is_the_inverse_of_supplied_volume():
    supply = Supply()
    plant = QuasiStaticArmPlant([SEG], supply=supply)
    area = plant.params.bore_area_m2
    for s in np.linspace(0.0, plant.stroke_m, 7):
        p = plant.pressures([[s, s]], q=np.zeros(1))[0, 0]
        v0 = SEG.volume_agonist_m3
        assert float(supplied_volume(p, np.array([v0, v0]), supply)[1]) == pytest.approx(
            area * s, rel=1e-9, abs=1e-15
        )


def test_monotone_and_antisymmetric_in_displacement():
    plant = QuasiStaticArmPlant([SEG])
    us = np.linspace(-0.02, 0.02, 41)
    q = np.array([plant.equilibrium(pistons(plant, u))[0] for u in us])
    assert np.all(np.diff(q) > 0)
    assert np.allclose(q, -q[::-1], atol=1e-12)
    # one cylinder alone: agonist drives +q, the antagonist the mirror image
    xs = np.linspace(0.0, plant.stroke_m, 11)
    qa = np.array([plant.equilibrium([[x, 0.0]])[0] for x in xs])
    qb = np.array([plant.equilibrium([[0.0, x]])[0] for x in xs])
    assert np.all(np.diff(qa) > 0)
    assert np.allclose(qb, -qa, atol=1e-12)


def test_equilibrium_is_the_moment_balance():
    plant = QuasiStaticArmPlant([SEG])
    x = pistons(plant, 0.008)
    q = plant.equilibrium(x)
    p = plant.pressures(x, q)[0]
    moment = SEG.gain_agonist_Nm_per_Pa * p[0] - SEG.gain_antagonist_Nm_per_Pa * p[1]
    assert moment == pytest.approx(SEG.stiffness_Nm_per_rad * q[0], rel=1e-9)


@pytest.mark.parametrize("tau", [0.05, 0.2])
def test_lag_time_constant_measured_from_a_step(tau):
    plant = QuasiStaticArmPlant([SEG], QuasiStaticParams(time_constant_s=tau))
    x = pistons(plant, 0.005)
    final = plant.equilibrium(x)[0]
    dt = 1e-4
    t, q = 0.0, 0.0
    while q < (1 - math.exp(-1)) * final:
        q_prev = q
        q = plant.step(x, dt)[0]
        t += dt
    # interpolate the crossing within the last step
    t_cross = t - dt * (q - (1 - math.exp(-1)) * final) / (q - q_prev)
    assert t_cross == pytest.approx(tau, rel=0.01)


def test_stick_slip_dead_band_then_jump():
    ms, mk = 2e-3, 1e-3
    params = QuasiStaticParams(time_constant_s=0.02, static_friction_Nm=ms, kinetic_friction_Nm=mk)
    plant = QuasiStaticArmPlant([SEG], params)
    free = QuasiStaticArmPlant(
        [SEG], params.replace(static_friction_Nm=0.0, kinetic_friction_Nm=0.0)
    )
    k = SEG.stiffness_Nm_per_rad
    dt, rate = 1e-3, 0.002  # a slow ramp of the differential displacement, m/s
    qs, qf, drive = [], [], []
    for i in range(2000):
        x = pistons(plant, rate * i * dt)
        drive.append(plant.static_curvature(x)[0])
        qs.append(plant.step(x, dt)[0])
        qf.append(free.step(x, dt)[0])
    qs, qf, drive = map(np.array, (qs, qf, drive))
    moving = np.nonzero(qs != 0.0)[0]
    assert moving.size, "the segment never broke away"
    first = moving[0]
    # dead band: stuck exactly until the unbalanced moment passes the static friction
    assert k * drive[first - 1] <= ms + 1e-12 < k * drive[first]
    assert qf[first // 2] > 0  # without friction it moves at once
    # then it slips: within a few lag times q jumps by about (ms - mk) / k
    later = first + int(5 * params.time_constant_s / dt)
    assert qs[later] - qs[first - 1] > 0.7 * (ms - mk) / k
    assert np.all(np.diff(qs) >= -1e-15)


def test_validation():
    with pytest.raises(ValidationError, match="kinetic_friction_Nm"):
        QuasiStaticParams(static_friction_Nm=1e-3, kinetic_friction_Nm=2e-3)
    plant = QuasiStaticArmPlant([SEG])
    with pytest.raises(ValidationError, match="outside the stroke"):
        plant.step([[plant.stroke_m + 1e-3, 0.0]], 1e-3)
    with pytest.raises(ValidationError, match="piston_positions"):
        plant.step([0.0, 0.0, 0.0], 1e-3)
    with pytest.raises(ValidationError, match="EI_Nm2"):
        SegmentModel(0.05, 0.0, 1e-7, 1e-7, 1e-6, 1e-6)


# ---- the ballooned-lumen plant of a generated segment -------------------------------------


@pytest.fixture(scope="module")
def cylindrical_segment():
    from fabkit.actuators import get_morphology

    m = get_morphology("cylindrical")
    return SegmentModel.from_actuator(m.build(m.params_class()))


def test_lumen_tables_are_the_bending_curve(cylindrical_segment):
    from fabkit.analysis.bending import bending_curve

    table = cylindrical_segment.lumen[0]
    assert table.gain_Nm_per_Pa[0] == pytest.approx(cylindrical_segment.gain_agonist_Nm_per_Pa)
    assert np.all(np.diff(table.gain_Nm_per_Pa) >= 0) and np.all(np.diff(table.EI_Nm2) >= 0)
    # the plant's static law at (p, 0) is the characterization's free angle M L / EI(p)
    plant = QuasiStaticArmPlant([cylindrical_segment])
    p = np.linspace(1e3, 0.99 * table.limit_pa, 7)
    q = [plant._curvature_at(np.array([[pi, 0.0]]))[0] for pi in p]
    from fabkit.actuators import get_morphology
    from fabkit.analysis.bending import chamber_model

    m = get_morphology("cylindrical")
    curve = bending_curve(chamber_model(m.build(m.params_class())), 1e7, max_angle_rad=math.inf)
    np.testing.assert_allclose(q, np.interp(p, curve.pressure_pa, curve.angle_rad), rtol=1e-3)


def test_lumen_plant_solves_the_gas_law(cylindrical_segment):
    plant = QuasiStaticArmPlant([cylindrical_segment] * 2)
    x = np.array([[0.2, 0.05], [0.0, 0.1]]) * plant.stroke_m
    q = np.array([0.1, -0.05])
    p = plant.pressures(x, q)
    g, s, _ = plant._lumen(p)
    chamber = plant._v0 * s + np.array([1.0, -1.0]) * g * q[:, None]
    vd, patm = plant.supply.dead_volume_m3, plant.supply.p_atm_pa
    gas = vd - plant.params.bore_area_m2 * x + chamber
    np.testing.assert_allclose((p + patm) * gas, patm * (vd + plant._v0), rtol=1e-10)


def test_lumen_plant_is_linear_at_small_pressure_and_stiffer_in_gain_beyond(cylindrical_segment):
    lumen = QuasiStaticArmPlant([cylindrical_segment])
    rest = QuasiStaticArmPlant([SegmentModel(**{**cylindrical_segment.__dict__, "lumen": None})])
    small = np.array([[1e-3 * lumen.stroke_m, 0.0]])
    assert lumen.equilibrium(small)[0] == pytest.approx(rest.equilibrium(small)[0], rel=2e-2)
    big = np.array([[0.2 * lumen.stroke_m, 0.0]])
    assert lumen.equilibrium(big)[0] > 2.0 * rest.equilibrium(big)[0]


def test_lumen_plant_is_antisymmetric_and_flags_the_limit(cylindrical_segment):
    plant = QuasiStaticArmPlant([cylindrical_segment])
    x = np.array([[0.15, 0.02]]) * plant.stroke_m
    q = plant.equilibrium(x)
    assert plant.equilibrium(x[:, ::-1])[0] == pytest.approx(-q[0], rel=1e-9)
    assert not plant.beyond_limit(plant.pressures(x, q)).any()
    over = np.array([[0.6 * plant.stroke_m, 0.0]])
    plant.step(over, 1e-2)
    assert plant.state.beyond_limit[0, 0] and not plant.state.beyond_limit[0, 1]
