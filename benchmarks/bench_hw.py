"""Hardware in the loop, emulated: latency from a motion-capture frame to the serial command
and loop jitter at 50 Hz, through the full stack (NatNet over loopback UDP, Algorithm 5.1,
the curvature PI, the workstation link, the safety layer, Jrk commands on a pseudo-terminal).

Run: ``python benchmarks/bench_hw.py [seconds]`` (default 10 s per configuration). Target:
median latency under 2 ms (issue 8). The emulated arm is the quasi-static plant, and in the last
case the 60-link MuJoCo chain (``arm_plants``), which the NatNet emulator steps in its own
thread every frame: the ``step ms`` column is its wall time per 20 ms frame (the quasi-static
plant's for the others). The thesis' MATLAB loop ran at 0.0169 +/- 0.0023 s (7.2.2.1); its
latency was not reported. Ratios below 1 meet the target.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from fabkit.control.controllers import from_ticks
from fabkit.control.hw.arm_plants import make_arm
from fabkit.control.hw.config import LinkConfig, RigConfig
from fabkit.control.hw.hil import run_hil
from fabkit.control.hw.rig_setup import arm_setup

TARGET_MEDIAN_MS = 2.0
RATE_HZ = 50.0


def step_ms(plant: str, cfg: RigConfig, frames: int = 250) -> float:
    """Median wall time [ms] of one frame's arm step (20 ms of simulated time at 50 Hz)."""
    setup = arm_setup(cfg)
    arm = make_arm(plant, setup)
    pre, u = 0.5 * setup.stroke_m, from_ticks(50.0, setup.stroke_m)
    times = []
    for k in range(frames):
        sign = 1.0 if (k // 25) % 2 == 0 else -1.0  # a 1 Hz square wave of 50 ticks
        pistons = np.tile([pre + sign * u, pre - sign * u], (setup.n, 1))
        t0 = time.perf_counter()
        arm.step(pistons, 1.0 / RATE_HZ)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def main(seconds: float = 10.0) -> None:
    base = RigConfig(name="bench", rate_hz=RATE_HZ)
    cases = {
        "with the UDP workstation link": (base, "quasistatic"),
        "direct (one workstation)": (
            dataclasses.replace(base, link=LinkConfig(enabled=False)),
            "quasistatic",
        ),
        "with the link, MuJoCo arm": (base, "mujoco"),
    }
    print(f"emulated rig, 6 segments / 12 Jrk channels, {RATE_HZ:g} Hz, {seconds:g} s each")
    print(
        f"{'configuration':<30}{'rate Hz':>8}{'median ms':>10}{'p99 ms':>8}{'max ms':>8}"
        f"{'jitter ms':>10}{'p99 dev':>8}{'target':>8}{'ratio':>7}{'step ms':>9}"
    )
    for label, (cfg, plant) in cases.items():
        r = run_hil(cfg, duration_s=seconds, plant=plant)
        lat, jit = r["latency_ms"], r["jitter_ms"]
        print(
            f"{label:<30}{r['loop_rate_hz']:>8.1f}{lat['median']:>10.3f}{lat['p99']:>8.3f}"
            f"{lat['max']:>8.3f}{jit['std']:>10.3f}{jit['p99_abs_dev']:>8.3f}"
            f"{TARGET_MEDIAN_MS:>8.1f}{lat['median'] / TARGET_MEDIAN_MS:>7.2f}"
            f"{step_ms(plant, cfg):>9.3f}"
        )


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
