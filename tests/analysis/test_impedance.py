"""Segment impedance, thesis eq. 6.11-6.17 (fabkit.analysis.impedance)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.actuators.base import Actuator, Part, frames_along_x
from fabkit.analysis.impedance import (
    DAMPING_TIME_S,
    THESIS_D_NMS_PER_RAD,
    THESIS_K_NM_PER_RAD,
    distributed_impedance,
    segment_impedance,
)
from fabkit.cli.analyze_impedance_cmd import impedance as impedance_cmd
from fabkit.errors import ValidationError
from fabkit.params import Params
from fabkit.solid import Solid


@dataclass(frozen=True)
class _BarParams(Params):
    prefix = "bar"


def bar(length=50.0, width=12.0, thickness=8.0, material="dragon-skin-10") -> Actuator:
    s = Solid.box_between((0, -width / 2, -thickness / 2), (length, width / 2, thickness / 2))
    return Actuator(
        "bar",
        _BarParams(),
        (Part("body", s, material, "soft-body"),),
        (),
        frames_along_x(length, (0, 0, -1), (0, 1, 0)),
    )


def test_eq_6_16_is_the_derivative_of_the_integrated_spring_energy():
    varrho, varsigma, delta, q = 3.0e4, 1.0e3, 0.01, 0.7
    k, d = distributed_impedance(varrho, varsigma, delta)
    # eq. 6.12-6.14 by quadrature: E(q) = int 1/2 varrho delta^2 q^2 d(delta); dE/dq = k q
    deltas = np.linspace(-delta, delta, 20001)
    energy = np.trapezoid(0.5 * varrho * deltas**2 * q**2, deltas)
    assert energy == pytest.approx(k * q**2 / 2, rel=1e-6)
    assert d / k == pytest.approx(varsigma / varrho)
    with pytest.raises(ValidationError):
        distributed_impedance(-1.0, 0.0, 0.01)


def test_homogeneous_bar_equals_beam_theory():
    imp = segment_impedance(bar())
    e, b, h, L = imp.youngs_modulus_pa, 12e-3, 8e-3, 50e-3
    assert imp.half_thickness_m == pytest.approx(h / 2)
    assert imp.width_m == pytest.approx(b)
    assert imp.stiffness_Nm_per_rad == pytest.approx(e * b * h**3 / 12 / L, rel=1e-9)
    assert imp.stiffness_ratio == pytest.approx(1.0, rel=1e-6)
    assert imp.damping_Nms_per_rad / imp.stiffness_Nm_per_rad == pytest.approx(DAMPING_TIME_S)
    assert imp.actuation_gain_Nm_per_Pa == {}


def test_damping_time_comes_from_the_thesis_identification():
    expected = THESIS_D_NMS_PER_RAD / np.mean(THESIS_K_NM_PER_RAD)
    assert expected == pytest.approx(DAMPING_TIME_S)
    assert 0.1 < DAMPING_TIME_S < 0.3
    with pytest.raises(ValidationError, match="damping_time_s"):
        segment_impedance(bar(), damping_time_s=-1.0)


def test_ribbed_film_stiffens_the_composite_beyond_eq_6_16():
    m = get_morphology("ribbed")
    imp = segment_impedance(m.build(m.params_class()))
    assert imp.material == "ecoflex-00-30"
    assert imp.stiffness_ratio > 1.0
    gains = imp.actuation_gain_Nm_per_Pa
    assert gains["agonist"] > 0
    assert gains["antagonist"] == pytest.approx(-gains["agonist"], rel=1e-6)
    # same order as the thesis' identified ribbed segments (7.2.2.2: 0.037-0.066 N m/rad)
    assert 0.01 < imp.beam_stiffness_Nm_per_rad < 0.2


def test_cli_json():
    res = CliRunner().invoke(impedance_cmd, ["pleated", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["stiffness_Nm_per_rad"] > 0
    assert data["damping_Nms_per_rad"] > 0
    assert set(data["actuation_gain_Nm_per_Pa"]) == {"agonist"}


@pytest.mark.parametrize("bad", [None, "0.2", np.array([1.0, 2.0]), float("nan"), -1.0, True])
def test_impedance_arguments_must_be_finite_numbers(bad):
    """None or text raised numpy's TypeError, an array 'truth value is ambiguous'."""
    with pytest.raises(ValidationError, match="must be a finite number >= 0"):
        distributed_impedance(bad, 1.0, 1.0)


@pytest.mark.parametrize("name", ["ribbed", "cylindrical", "pleated"])
def test_the_static_gain_is_the_bending_models(name):
    """G L_c / EI_c over the chamber span, as analysis.bending and the FEM have it: over the
    whole length the cylindrical segment's (a 40 mm channel in a 61 mm body) was 47 % high."""
    from fabkit.analysis.bending import chamber_model

    m = get_morphology(name)
    act = m.build(m.params_class())
    imp = segment_impedance(act)
    assert imp.angle_per_pressure_rad_per_Pa() == pytest.approx(
        chamber_model(act).angle_per_pressure_rad_per_Pa, rel=1e-9
    )
    whole = imp.actuation_gain_Nm_per_Pa["agonist"] / imp.beam_stiffness_Nm_per_rad
    if name == "pleated":  # the pleats span the segment
        assert imp.angle_per_pressure_rad_per_Pa() == pytest.approx(whole, rel=1e-9)
    else:
        assert imp.angle_per_pressure_rad_per_Pa() < whole
