"""Mold-set time per stage (generate, verify, export) for each morphology and process.

Run: ``python benchmarks/bench_molds.py``. For each default design issue 3 names and each
registered process that can make it, prints the best of REPEATS runs of each stage, the total
beside the target (a full mold set with verification under 2 s per default design, issue 3) and
their ratio, and whether every check passed. A process that refuses a design (lost wax and
the ribbed segment's portless channels) says why; processes whose module is not installed yet
are listed as unavailable. The build sheet (numbers and BUILD.md, without the matplotlib previews)
is timed as an extra column outside the target.
"""

from __future__ import annotations

import time

from fabkit.actuators import get_morphology
from fabkit.errors import ValidationError
from fabkit.molds import REGISTRY as PROCESSES
from fabkit.molds import processes_for
from fabkit.molds.buildsheet import build_markdown, make_build_sheet
from fabkit.molds.export import package_files
from fabkit.molds.verify import verify

#: Issue 3: a full mold set with verification under 2 s per default design.
TARGET_S = 2.0
REPEATS = 2

#: The morphologies to time (issue 3's benchmark list), each by every process that can make it.
CASES = ("ribbed", "cylindrical", "pleated", "fish_tail", "finger")


def measure(morphology: str, process: str) -> tuple[float, float, float, float, bool, int]:
    """Best (generate, verify, export, build sheet) seconds, checks passed, part count."""
    morph = get_morphology(morphology)
    actuator = morph.build(morph.params_class())
    proc = PROCESSES[process]
    best = [float("inf")] * 4
    passed, count = False, 0
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        ms = proc.make(actuator)
        for p in ms.parts:
            p.solid.manifold.status()  # force the lazy CSG tree inside "generate"
        t1 = time.perf_counter()
        ms = ms.with_report(verify(ms))
        t2 = time.perf_counter()
        files, _ = package_files(ms)
        t3 = time.perf_counter()
        build_markdown(make_build_sheet(ms))
        t4 = time.perf_counter()
        best = [min(b, t) for b, t in zip(best, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True)]
        passed, count = ms.report.passed, len(ms.parts)
        assert files
    return (*best, passed, count)


def main() -> None:
    header = (
        f"{'morphology':<12}{'process':<17}{'parts':>6}{'generate s':>11}{'verify s':>10}"
        f"{'export s':>10}{'total s':>9}{'target s':>10}{'ratio':>7}{'checks':>8}{'sheet s':>9}"
    )
    print(header)
    print("-" * len(header))
    for morphology in CASES:
        for process in processes_for(morphology):
            proc = PROCESSES[process]
            if not proc.available:
                print(f"{morphology:<12}{process:<17}  not available in this version yet")
                continue
            try:
                g, v, e, s, passed, n = measure(morphology, process)
            except ValidationError as exc:
                print(f"{morphology:<12}{process:<17}  refused: {str(exc).split(': ', 1)[-1]}")
                continue
            total = g + v + e
            print(
                f"{morphology:<12}{process:<17}{n:>6}{g:>11.3f}{v:>10.3f}{e:>10.3f}{total:>9.3f}"
                f"{TARGET_S:>10.2f}{total / TARGET_S:>7.2f}{'pass' if passed else 'FAIL':>8}"
                f"{s:>9.3f}"
            )
    print(
        "ratio = (generate + verify + export) / target (under 1 meets it); export = meshes, "
        "hashes and manifest in memory, no disk; best of "
        f"{REPEATS} runs at the default 48 segments"
    )


if __name__ == "__main__":
    main()
