"""Hardware in the loop, emulated: latency from a motion-capture frame to the serial command
and loop jitter at 50 Hz, through the full stack (NatNet over loopback UDP, Algorithm 5.1,
the curvature PI, the workstation link, the safety layer, Jrk commands on a pseudo-terminal).

Run: ``python benchmarks/bench_hw.py [seconds]`` (default 10 s per configuration). Target:
median latency under 2 ms (issue 8). The thesis' MATLAB loop ran at 0.0169 +/- 0.0023 s
(7.2.2.1); its latency was not reported. Ratios below 1 meet the target.
"""

from __future__ import annotations

import dataclasses
import sys

from fabkit.control.hw.config import LinkConfig, RigConfig
from fabkit.control.hw.hil import run_hil

TARGET_MEDIAN_MS = 2.0
RATE_HZ = 50.0


def main(seconds: float = 10.0) -> None:
    base = RigConfig(name="bench", rate_hz=RATE_HZ)
    cases = {
        "with the UDP workstation link": base,
        "direct (one workstation)": dataclasses.replace(base, link=LinkConfig(enabled=False)),
    }
    print(f"emulated rig, 6 segments / 12 Jrk channels, {RATE_HZ:g} Hz, {seconds:g} s each")
    print(
        f"{'configuration':<32}{'rate Hz':>8}{'median ms':>10}{'p99 ms':>8}{'max ms':>8}"
        f"{'jitter ms':>10}{'p99 dev':>8}{'target':>8}{'ratio':>7}"
    )
    for label, cfg in cases.items():
        r = run_hil(cfg, duration_s=seconds)
        lat, jit = r["latency_ms"], r["jitter_ms"]
        print(
            f"{label:<32}{r['loop_rate_hz']:>8.1f}{lat['median']:>10.3f}{lat['p99']:>8.3f}"
            f"{lat['max']:>8.3f}{jit['std']:>10.3f}{jit['p99_abs_dev']:>8.3f}"
            f"{TARGET_MEDIAN_MS:>8.1f}{lat['median'] / TARGET_MEDIAN_MS:>7.2f}"
        )


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
