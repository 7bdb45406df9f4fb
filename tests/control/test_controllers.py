"""Cascaded configuration controller (Fig. 5-3) on the quasi-static plant."""

from __future__ import annotations

import numpy as np
import pytest

from fabkit.control.controllers import (
    TICKS_FULL_SCALE,
    ConfigurationController,
    ConfigurationControllerParams,
    from_ticks,
    lambda_tuning,
    run_closed_loop,
    to_ticks,
)
from fabkit.control.sim.quasistatic import QuasiStaticArmPlant, SegmentModel
from fabkit.errors import ValidationError

SEG = SegmentModel(0.0378, 1.5e-3, 4.14e-7, 4.14e-7, 1.03e-6, 1.03e-6)
#: Desired closed-loop time constant of the lambda tuning (s).
LAMBDA_S = 0.3


def static_gain(plant, params):
    """dq/du at the pre-load, by central differences on the plant's equilibrium."""
    du, x0 = 1e-5, params.preload_m
    q = [plant.equilibrium(np.tile([x0 + s, x0 - s], (plant.n, 1)))[0] for s in (du, -du)]
    return (q[0] - q[1]) / (2 * du)


def tuned(n=6, **changes):
    plant = QuasiStaticArmPlant([SEG] * n)
    base = ConfigurationControllerParams()
    kp, ki = lambda_tuning(static_gain(plant, base), plant.params.time_constant_s, LAMBDA_S)
    return ConfigurationController(n, base.replace(kp=kp, ki=ki, **changes)), plant


def test_step_response_settles_without_steady_state_error():
    ctl, plant = tuned()
    ref = np.array([0.5, -0.5, 0.5, -0.5, 0.5, -0.5])
    res = run_closed_loop(ctl, plant, ref, 4.0)
    settle = res.settling_time(0.01)  # 2 % of the step
    assert np.all(settle < 1.5), settle
    overshoot = np.max(np.abs(res.q) - 0.5, axis=0) / 0.5
    assert np.all(overshoot < 0.05), overshoot
    assert np.allclose(res.q[-1], ref, atol=1e-3)  # the integrator removes the offset


def test_proportional_only_leaves_an_offset():
    ctl, plant = tuned(n=1)
    ctl = ConfigurationController(1, ctl.params.replace(ki=0.0))
    res = run_closed_loop(ctl, plant, np.array([0.5]), 4.0)
    assert abs(res.q[-1, 0] - 0.5) > 0.05


def test_pistons_move_in_opposition():
    ctl, plant = tuned(n=2)
    res = run_closed_loop(ctl, plant, np.array([0.4, -0.2]), 1.0)
    x0 = ctl.params.preload_m
    assert np.allclose(res.pistons[..., 0] - x0, -(res.pistons[..., 1] - x0), atol=1e-12)
    assert np.all(res.pistons[-1, 0, 0] > x0) and np.all(res.pistons[-1, 1, 0] < x0)


def test_piston_speed_limited():
    ctl, _ = tuned(n=1)
    ctl.outer_step([3.0], [0.0])
    xs = np.array([ctl.inner_step() for _ in range(200)])
    speed = np.abs(np.diff(xs[:, 0, 0])) * ctl.params.inner_rate_hz
    assert speed.max() <= ctl.params.max_piston_speed_m_s * (1 + 1e-9)
    assert speed.max() > 0.9 * ctl.params.max_piston_speed_m_s


def _saturate_and_return(anti_windup):
    ctl, plant = tuned(n=1, displacement_limit_m=0.006, anti_windup=anti_windup)
    res = run_closed_loop(ctl, plant, lambda t: np.array([1.5 if t < 3.0 else 0.2]), 6.0)
    return res


def test_saturation_and_anti_windup_recovery():
    good, plain = _saturate_and_return("back-calculation"), _saturate_and_return("none")
    lim = 0.006
    phase1 = good.t < 3.0
    assert np.all(np.abs(good.u) <= lim + 1e-15)
    assert good.saturated[phase1][-10:].all()  # the target beyond the stroke saturates
    after = good.t >= 3.0
    # back-calculation: no windup overshoot past the new target, and a quick recovery
    assert good.q[after, 0].min() > 0.2 - 0.01
    assert abs(good.q[-1, 0] - 0.2) < 5e-3
    assert good.saturated[after, 0].sum() <= 2
    # the plain integrator wound up over the saturated phase: it is still saturated 3 s later
    assert plain.saturated[after, 0].sum() > 0.9 * after.sum()
    assert plain.q[-1, 0] - 0.2 > 0.1


def test_conditional_integration_recovers_without_windup():
    res = _saturate_and_return("conditional")
    after = res.t >= 3.0
    assert res.saturated[after, 0].sum() <= 2
    assert abs(res.q[-1, 0] - 0.2) < 5e-3


def test_ticks_map():
    stroke = ConfigurationControllerParams().stroke_m
    assert to_ticks(0.0) == 0 and to_ticks(stroke) == pytest.approx(TICKS_FULL_SCALE)
    x = np.linspace(0, stroke, 5)
    assert np.allclose(from_ticks(to_ticks(x)), x)


def test_params_rules():
    with pytest.raises(ValidationError, match="inner_rate_hz"):
        ConfigurationControllerParams(inner_rate_hz=1010.0)
    with pytest.raises(ValidationError, match="displacement_limit_m"):
        ConfigurationControllerParams(preload_fraction=0.1, displacement_limit_m=0.01)
    with pytest.raises(ValidationError, match="anti_windup"):
        ConfigurationControllerParams(anti_windup="clamp")
    with pytest.raises(ValidationError):
        lambda_tuning(-1.0, 0.2, 0.3)


def _outer_run(ctl, e_seq):
    """Outputs ``u`` of ``ctl`` over a sequence of curvature errors (q_meas = 0)."""
    return np.array([(ctl.outer_step(e, np.zeros(ctl.n)), ctl.u.copy())[1] for e in e_seq])


@pytest.mark.parametrize("anti_windup", ["back-calculation", "conditional", "none"])
def test_per_segment_gains_act_like_separate_controllers(anti_windup):
    """Array gains: each segment behaves exactly like a one-segment controller with its own
    scalar gains (including saturation and anti-windup); equal arrays equal the scalars."""
    params = ConfigurationControllerParams(anti_windup=anti_windup, displacement_limit_m=0.004)
    kp = np.array([0.002, 0.01, 0.0, 0.03])
    ki = np.array([0.01, 0.0, 0.05, 0.2])
    rng = np.random.default_rng(7)
    errors = rng.uniform(-0.6, 0.6, (60, 4))  # big enough to saturate the stiff segments
    vec = _outer_run(ConfigurationController(4, params, kp=kp, ki=ki), errors)
    for j in range(4):
        one = ConfigurationController(1, params.replace(kp=kp[j], ki=ki[j]))
        np.testing.assert_array_equal(vec[:, j], _outer_run(one, errors[:, j : j + 1])[:, 0])
    assert np.any(np.abs(vec) >= 0.004 - 1e-15)  # the saturated branch was exercised
    same = ConfigurationController(4, params.replace(kp=0.01, ki=0.05), kp=[0.01] * 4, ki=0.05)
    scalar = ConfigurationController(4, params.replace(kp=0.01, ki=0.05))
    np.testing.assert_array_equal(_outer_run(same, errors), _outer_run(scalar, errors))


def test_per_segment_gains_are_validated():
    with pytest.raises(ValidationError, match=r"controller\.kp: expected one finite gain"):
        ConfigurationController(3, kp=[0.01, 0.02])
    with pytest.raises(ValidationError, match=r"controller\.ki\[1\] = -1.*must lie in 0\.\.100"):
        ConfigurationController(2, ki=[0.1, -1.0])
    with pytest.raises(ValidationError, match=r"controller\.kp: expected"):
        ConfigurationController(2, kp=[0.01, np.nan])
    ctl = ConfigurationController(2)
    assert ctl.kp.tolist() == [0.01, 0.01] and ctl.ki.tolist() == [0.05, 0.05]  # the params'
