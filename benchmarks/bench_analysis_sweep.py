"""Sweep throughput with 1 and 2 local workers on the same 24-point ribbed sweep.

Run: ``python benchmarks/bench_analysis_sweep.py``. The geometry kernel already spreads one
design over several threads, so "1 worker" is measured twice: in-process on all cores (what
``--workers 1`` does) and in a child process pinned to one core with ``taskset`` (the fair
per-worker baseline; 2 workers pin themselves to one core each). Prints points per second, the
speed-ups and the target (2 workers at least 1.7x one worker on one core).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from fabkit.analysis.sweep import run_sweep
from fabkit.analysis.sweep_spec import parse_sweep

TARGET_SPEEDUP = 1.7
SPEC = {
    "sweep": {"name": "bench", "base": "ribbed"},
    "axes": {
        "channel_count": {"values": [8, 9, 10, 11, 12, 13]},
        "channel_width": {"grid": ["2.0mm", "3.5mm", 4]},
    },
    "metrics": {"names": ["chamber_volume_ml", "mass_g", "min_wall_mm"]},
}


def rate(out: Path, workers: int) -> float:
    summary = run_sweep(parse_sweep(SPEC), out, workers=workers)
    return summary.evaluated / summary.elapsed_s


def pinned_rate(out: Path) -> float | None:
    if shutil.which("taskset") is None:
        return None
    code = (
        f"import json,sys; sys.path[:0] = {sys.path!r}; "
        "from benchmarks.bench_analysis_sweep import rate; from pathlib import Path; "
        f"print(json.dumps(rate(Path({str(out)!r}), 1)))"
    )
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(
        ["taskset", "-c", "0", sys.executable, "-c", code],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(done.stdout.strip().splitlines()[-1]))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        shared = rate(Path(tmp) / "shared", 1)
        single = pinned_rate(Path(tmp) / "single")
        double = rate(Path(tmp) / "double", 2)
    print(f"{'1 worker, all cores':<26}{shared:6.2f} points/s")
    if single is not None:
        print(f"{'1 worker, one core':<26}{single:6.2f} points/s")
    print(f"{'2 workers':<26}{double:6.2f} points/s")
    if single is not None:
        s = double / single
        print(
            f"speed-up 2 workers vs 1 worker on one core: {s:.2f}x   target "
            f"{TARGET_SPEEDUP:.1f}x   ratio {s / TARGET_SPEEDUP:.2f}"
        )
    print(f"speed-up 2 workers vs 1 worker on all cores: {double / shared:.2f}x")


if __name__ == "__main__":
    main()
