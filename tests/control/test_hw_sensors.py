"""Bend- and force-sensor calibration curves (thesis 3.6.2.3-3.6.2.4, Fig. 3-23)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fabkit.control.hw.sensors import (
    FORCE_RANGE_N,
    BendSensor,
    ContactDetector,
    ForceSensor,
    diameter_to_curvature,
    fit_curve,
)
from fabkit.errors import ValidationError

RNG = np.random.default_rng(7)
# A synthetic bend sensor: readings rise faster at high curvature (3.6.2.4), in 10-bit ADC units.
KAPPA = np.linspace(10.0, 80.0, 30)  # 1/m: diameters of 200 mm down to 25 mm
TRUE = (300.0, 2.0, 0.05)  # reading = 300 + 2 kappa + 0.05 kappa^2


def truth(k):
    return TRUE[0] + TRUE[1] * k + TRUE[2] * k**2


def test_exact_data_recovers_the_polynomial():
    curve = fit_curve(KAPPA, truth(KAPPA), degree=2)
    np.testing.assert_allclose(curve.coefficients, TRUE[::-1], rtol=1e-8)
    assert curve.report.r_squared == pytest.approx(1.0)
    assert curve.report.monotone == "increasing" and curve.report.points == 30


def test_noisy_fit_reports_its_residual():
    noise = RNG.normal(0.0, 2.0, KAPPA.size)
    curve = fit_curve(KAPPA, truth(KAPPA) + noise, degree=2)
    assert 1.0 < curve.report.rms_residual < 3.0  # ~ the noise level (2 units)
    assert curve.report.max_residual >= curve.report.rms_residual
    assert curve.report.r_squared > 0.999


@given(st.floats(10.0, 80.0))
def test_inverse_round_trips_on_the_calibrated_range(kappa):
    curve = fit_curve(KAPPA, truth(KAPPA), degree=2)
    x, ok = curve.inverse(curve.reading(kappa))
    assert bool(ok)
    assert float(x) == pytest.approx(kappa, abs=1e-8)


def test_readings_outside_the_range_are_clipped_and_flagged():
    curve = fit_curve(KAPPA, truth(KAPPA), degree=2)
    x, ok = curve.inverse([0.0, truth(40.0), 1e6, np.nan])
    assert list(ok) == [False, True, False, False]
    assert x[0] == pytest.approx(10.0) and x[2] == pytest.approx(80.0) and np.isnan(x[3])


def test_a_decreasing_sensor_inverts_too():
    curve = fit_curve(KAPPA, 1000.0 - truth(KAPPA), degree=2)
    assert curve.report.monotone == "decreasing"
    assert float(curve.inverse(1000.0 - truth(33.0))[0]) == pytest.approx(33.0)


def test_a_non_monotone_fit_is_refused():
    with pytest.raises(ValidationError, match="not monotone"):
        fit_curve(KAPPA, (KAPPA - 45.0) ** 2, degree=2)


@pytest.mark.parametrize(("degree", "match"), [(0, "degree"), (6, "degree"), (True, "degree")])
def test_bad_degrees(degree, match):
    with pytest.raises(ValidationError, match=match):
        fit_curve(KAPPA, truth(KAPPA), degree=degree)


def test_too_few_or_bad_points():
    with pytest.raises(ValidationError, match="distinct points"):
        fit_curve([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], degree=2)
    with pytest.raises(ValidationError, match="finite"):
        fit_curve([1.0, 2.0, np.nan, 4.0], [1.0, 2.0, 3.0, 4.0], degree=1)


def test_bend_sensor_from_diameters_like_fig_3_23a():
    diameters = np.linspace(0.025, 0.2, 15)  # m
    readings = truth(2.0 / diameters)
    sensor = BendSensor.from_diameters(diameters, readings, degree=2)
    kappa, ok = sensor.curvature(truth(2.0 / 0.05))
    assert bool(ok) and float(kappa) == pytest.approx(40.0, rel=1e-8)
    np.testing.assert_allclose(diameter_to_curvature([0.05, 0.1]), [40.0, 20.0])
    with pytest.raises(ValidationError, match="diameter"):
        diameter_to_curvature(0.0)


def test_force_sensor_contact_has_hysteresis():
    force = np.linspace(0.0, FORCE_RANGE_N, 12)
    readings = 50.0 + 180.0 * force  # conductance-like, linear in force
    sensor = ForceSensor(fit_curve(force, readings, degree=1), ContactDetector(0.2, 0.1))
    f, ok = sensor.force(50.0 + 180.0 * 1.0)
    assert bool(ok) and float(f) == pytest.approx(1.0)
    seq = 50.0 + 180.0 * np.array([0.0, 0.15, 0.25, 0.15, 0.12, 0.05, 0.15])
    assert sensor.contact(seq).tolist() == [False, False, True, True, True, False, False]


def test_contact_thresholds_validate():
    with pytest.raises(ValidationError, match="off_N"):
        ContactDetector(on_N=0.1, off_N=0.2)
    with pytest.raises(ValidationError, match=r"4\.5 N"):
        ContactDetector(on_N=5.0, off_N=0.1)
    assert ContactDetector().update(float("nan")) is False
