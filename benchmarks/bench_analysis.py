"""All analysis benchmarks in one run: Algorithm 3.1 throughput (vectorised vs scalar), one
static FEM solve per morphology, and sweep throughput with 1 and 2 workers.

Run: ``python benchmarks/bench_analysis.py`` (each part can also run on its own).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import bench_analysis_channel, bench_analysis_fem, bench_analysis_sweep


def main() -> None:
    for title, module in (
        ("Algorithm 3.1 (channel deformation)", bench_analysis_channel),
        ("FEM static solve", bench_analysis_fem),
        ("sweep throughput", bench_analysis_sweep),
    ):
        print(f"\n== {title} ==")
        module.main()


if __name__ == "__main__":
    main()
