"""Hardware in the loop on the emulated rig (real ptys, loopback UDP): nominal and faults.

Runs are short (1-2 s of wall clock each); assertions are on counts and invariants with
generous bounds, never on exact timings.
"""

from __future__ import annotations

import ast
import dataclasses
import pathlib

import numpy as np
import pytest

from fabkit.control.controllers import lambda_tuning
from fabkit.control.hw import hil, hil_tools
from fabkit.control.hw.config import ControlConfig, LinkConfig, RigConfig
from fabkit.control.hw.hil import HilAborted, HilFaults, controller_for, run_hil, segment_gains
from fabkit.control.hw.hil_tools import (
    arm_setup,
    calibrate,
    default_channels,
    default_limits,
    probe,
)
from fabkit.errors import HardwareError, ValidationError

RIG = RigConfig(name="test")
# The same rig with watchdog and hold timeouts well above any scheduling hiccup of a loaded
# 2-core machine, for the runs whose subject is not a timeout (nominal runs, loss, malformed
# packets, a backward clock jump): a 0.1 s stall of the test process must not latch there.
PATIENT = dataclasses.replace(
    RIG,
    mocap=dataclasses.replace(RIG.mocap, hold_timeout_s=0.5),
    safety=dataclasses.replace(RIG.safety, loop_timeout_s=0.5, measurement_timeout_s=0.6),
)


def check_safety(report):
    """Nothing outside the limits ever reached the serial line."""
    assert report["limits_exceeded"] == 0
    assert report["serial_writes"] > 0


def unstalled_run(*args, attempts: int = 3, fresh_share: float = 0.0, **kwargs):
    """:func:`run_hil`, run again (up to ``attempts``) while the machine stalled the loop, for
    the assertions on the loop rate; every run's safety is checked. A run without injected
    loss whose updates are under ``fresh_share`` fresh was stalled too: the frames came over
    half a period late (the emulator's thread was not scheduled), while the loop's own
    intervals stayed steady (CI: 81 fresh of 101 updates, p99 deviation under 40 ms)."""
    for _ in range(attempts):
        report = run_hil(*args, **kwargs)
        check_safety(report)
        # stalled: the other test worker's numpy held the 2-core machine (hil.STALL_PERIODS)
        steady = not report["jitter_ms"]["stalled"]
        if steady and report["fresh_updates"] >= fresh_share * report["updates"]:
            break
    return report


def test_nominal_run_tracks_and_reports():
    r = unstalled_run(PATIENT, duration_s=2.0, fresh_share=0.9)
    assert 40 < r["loop_rate_hz"] < 60  # 50 Hz frames drive the loop
    assert r["fresh_updates"] >= 0.9 * r["updates"]
    assert r["dropped_packets"] == 0 and r["limit_violations"] == 0
    assert r["latency_ms"]["samples"] >= 0.9 * r["fresh_updates"]
    assert 0 < r["latency_ms"]["median"] < 20  # generous; the benchmark measures it
    assert r["safe_state_events"] == [] and r["safety"]["final_state"] == "ok"
    assert r["tracking"]["estimate_error_rad"] < 1e-3  # mocap sees what the plant does
    assert r["link"]["accepted"] == r["link"]["sent"]
    assert r["mocap"]["keepalives"] >= 1 and r["mocap"]["emulator_expired"] == 0  # unicast
    assert r["tracking"]["l2_rad"] < 0.26  # below the reference amplitude pi/12: it follows


def test_the_mujoco_arm_runs_the_same_stack_and_tracks():
    """The 60-link MuJoCo chain driven through the actuation map (7.9) behind the same Jrk
    and NatNet emulators: same loop rate, same safety, and it follows the reference."""
    r = unstalled_run(PATIENT, duration_s=2.0, plant="mujoco", fresh_share=0.9)
    assert r["plant"]["plant"] == "mujoco" and r["plant"]["links"] == 60
    assert r["plant"]["zeta_Nm_per_tick"] > 0
    assert 40 < r["loop_rate_hz"] < 60 and r["safety"]["final_state"] == "ok"
    assert r["fresh_updates"] >= 0.9 * r["updates"] and r["limit_violations"] == 0
    assert r["tracking"]["estimate_error_rad"] < 1e-3  # markers of the MuJoCo link frames
    assert r["tracking"]["l2_rad"] < 0.26  # below the reference amplitude pi/12


def test_each_segment_gets_its_own_calibrated_gain():
    gains = (200.0, 250.0, 270.0, 300.0, 350.0, 400.0)
    cfg = dataclasses.replace(RIG, control=ControlConfig(static_gain_rad_per_m=gains))
    setup = arm_setup(cfg)
    kp, ki = segment_gains(cfg, setup)
    for g, p_, i_ in zip(gains, kp, ki, strict=True):
        assert (p_, i_) == lambda_tuning(g, setup.time_constant_s, cfg.control.lambda_s)
    ctl = controller_for(cfg, setup, default_channels(cfg, setup))
    np.testing.assert_array_equal(ctl.kp, kp)
    np.testing.assert_array_equal(ctl.ki, ki)
    # the same error moves each segment's piston in proportion to 1 / its gain
    ctl.outer_step(np.full(6, 0.01), np.zeros(6))
    np.testing.assert_allclose(ctl.u * np.array(gains), ctl.u[0] * gains[0], rtol=1e-12)
    # uncalibrated: the model's gain on every segment
    kp0, _ = segment_gains(RIG, arm_setup(RIG))
    assert np.all(kp0 == kp0[0])


def test_thirty_percent_mocap_loss_keeps_the_loop_going_on_held_estimates():
    r = unstalled_run(PATIENT, duration_s=2.0, faults=HilFaults(mocap_loss=0.3), seed=3)
    lost = r["mocap"]["emulator_dropped"]
    assert lost > 0 and r["held_updates"] > 0
    assert r["mocap"]["lost"] <= lost and r["dropped_packets"] >= r["mocap"]["lost"]
    assert 40 < r["loop_rate_hz"] < 60  # held updates fill the gaps
    assert r["safety"]["final_state"] == "ok"  # no gap outlasted the (patient) hold timeout
    assert r["fresh_updates"] > r["held_updates"]  # it recovers after every loss


def test_a_vanishing_serial_port_latches_the_safe_state_and_says_so():
    with pytest.raises(HilAborted, match=r"vanished.*safe state 'hold' latched") as info:
        run_hil(RIG, duration_s=3.0, faults=HilFaults(vanish_at_s=0.5))
    report = info.value.report
    assert isinstance(info.value, HardwareError)
    assert report["safety"]["final_state"] == "hold"
    assert report["safe_state_events"][0]["state"] == "hold"
    assert "vanished" in report["fault"]
    assert report["duration_s"] < 2.5  # stopped, did not run on


def test_an_adversarial_controller_never_gets_past_the_limits():
    r = run_hil(RIG, duration_s=1.0, faults=HilFaults(adversarial=True), seed=5)
    check_safety(r)
    assert r["limit_violations"] > 0
    s = r["safety"]
    assert s["nonfinite"] > 0 and s["clipped"] > 0 and s["rate_limited"] > 0


def test_malformed_mocap_packets_are_counted_and_ignored():
    r = run_hil(PATIENT, duration_s=1.0, faults=HilFaults(malformed_every=2))
    check_safety(r)
    assert r["mocap"]["malformed"] > 10
    assert r["safety"]["final_state"] == "ok" and r["fresh_updates"] > 40


def test_a_backward_clock_jump_is_absorbed():
    r = run_hil(PATIENT, duration_s=1.5, faults=HilFaults(clock_jumps=((0.5, -5.0),)))
    check_safety(r)
    assert r["clock_jumps"] >= 1
    assert r["safety"]["final_state"] == "ok"


def test_a_forward_clock_jump_looks_like_a_stall_and_holds():
    r = run_hil(RIG, duration_s=1.5, faults=HilFaults(clock_jumps=((0.5, 5.0),)))
    check_safety(r)
    assert r["safety"]["final_state"] == "hold"
    assert "stalled" in r["safe_state_events"][0]["reason"]


def test_multicast_mocap_without_the_link():
    cfg = dataclasses.replace(
        PATIENT,
        mocap=dataclasses.replace(PATIENT.mocap, multicast="239.255.42.99"),
        link=LinkConfig(enabled=False),
    )
    r = run_hil(cfg, duration_s=1.0)
    check_safety(r)
    assert r["link"] is None and r["fresh_updates"] > 40


def test_bad_arguments():
    with pytest.raises(ValidationError, match="controller"):
        run_hil(RIG, duration_s=1.0, controller="impedance")
    with pytest.raises(ValidationError, match="duration"):
        run_hil(RIG, duration_s=0.0)
    with pytest.raises(ValidationError, match=r"loss"):
        run_hil(RIG, duration_s=1.0, faults=HilFaults(mocap_loss=1.5))


def test_default_channels_and_limits_come_from_the_model():
    setup = arm_setup(RIG)
    lo, hi = default_limits(RIG, setup)
    assert 0 <= lo < 500 < hi <= 1000 and lo + hi == pytest.approx(1000, abs=0.2)
    chans = default_channels(RIG, setup)
    assert len(chans) == 12 and len({c.device for c in chans}) == 12
    assert setup.static_gain > 0 and 0 < setup.safe_excursion_m < setup.stroke_m / 2


def test_probe_reads_every_channel_and_a_frame():
    result = probe(RIG)
    assert len(result["channels"]) == 12
    assert all(ch["feedback"] == 2048 for ch in result["channels"])  # at the pre-load
    assert all(ch["error_flags"] & 1 for ch in result["channels"])  # awaiting command
    assert result["mocap"]["estimate_ok"]
    np.testing.assert_allclose(result["mocap"]["q_rad"], 0.0, atol=1e-6)


def test_calibrate_recovers_the_model_gain():
    result = calibrate(RIG, levels=3, settle_s=1.0)
    gains = np.array(result["static_gain_rad_per_m"])
    assert np.all(gains > 0)
    # the emulated arm is the model: the fitted slope matches the model's local gain within
    # its nonlinearity over the stepped range
    np.testing.assert_allclose(gains, result["model_gain_rad_per_m"], rtol=0.2)
    assert min(result["r_squared"]) > 0.95
    assert max(result["tracking_error_ticks"].values()) < 5.0
    assert result["warnings"] == []


def test_calibrate_says_when_the_arm_had_no_time_to_settle():
    """0.2 s is a fraction of the arm's response: the fit is a straight line through readings
    taken mid-swing (R^2 = 1 with two levels) and its gain is far off; the result says so."""
    result = calibrate(RIG, levels=2, settle_s=0.2)
    assert any("still moving" in w for w in result["warnings"])
    assert any("the model's" in w for w in result["warnings"])


def test_calibrate_on_the_mujoco_arm_recovers_its_linear_gain():
    """The chain is linear in the placement (tau = zeta l, q = tau / k): the fit is a straight
    line through the origin whose slope is the quasi-static gain it was built from."""
    result = calibrate(RIG, levels=3, settle_s=1.5, plant="mujoco")
    assert result["plant"] == "mujoco"
    gains = np.array(result["static_gain_rad_per_m"])
    # the swing has not quite died out after 1.5 s (an underdamped mode): a few percent; where
    # the loop samples it depends on wall-clock timing (0.988 seen on a loaded machine, > 0.993
    # when quiet), so the linearity bound leaves room for that
    np.testing.assert_allclose(gains, result["model_gain_rad_per_m"], rtol=0.1)
    assert min(result["r_squared"]) > 0.98
    swing = np.max(np.abs(result["q_rad"]))
    assert max(abs(b) for b in result["offset_rad"]) < 0.1 * swing  # through the origin


def test_the_rig_and_bench_tools_are_still_importable_from_hil():
    """``hil`` re-exports what moved to ``hil_tools`` (the same objects, listed in __all__)."""
    moved = set(hil_tools.__all__) - {"Rig"}
    assert moved <= set(hil.__all__)
    for name in moved:
        assert getattr(hil, name) is getattr(hil_tools, name), name
    assert "hil" not in _sibling_imports(hil_tools)  # hil_tools stays below hil: no cycle


def _sibling_imports(module) -> set[str]:
    """Names of the ``fabkit.control.hw`` modules that ``module`` imports (``from .x``)."""
    tree = ast.parse(pathlib.Path(module.__file__).read_text())
    return {
        node.module.split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module
    }


def test_a_loop_held_by_the_machine_is_reported_stalled():
    """jitter_ms.stalled: 99th-percentile deviation of STALL_PERIODS periods or more. A slow
    but steady loop (every interval 30 ms at a 20 ms period) is not; one held 50 ms in 2 % of
    its intervals is; an empty run is not."""
    from fabkit.control.hw.hil import STALL_PERIODS, _jitter

    period = 0.02
    steady = _jitter(np.full(200, 0.03), period)
    assert steady["stalled"] is False and steady["p99_abs_dev"] == pytest.approx(10.0)
    held = np.full(200, period)
    held[:4] = period + 0.05
    stalled = _jitter(held, period)
    assert stalled["stalled"] is True and stalled["p99_abs_dev"] >= STALL_PERIODS * period * 1e3
    assert _jitter(np.zeros(0), period)["stalled"] is False
