"""Design sweeps: evaluate metrics over a parameter space, store every point as it finishes.

``run_sweep(spec, out_dir, workers=N, scheduler=None, resume=False)`` validates every point
first, then evaluates the missing ones on local processes (default) or a Dask cluster
(``scheduler="tcp://host:port"``, needs the optional ``dask[distributed]`` extra), writing each
result to ``out_dir/results.sqlite`` in its own transaction. ``--resume`` runs only the points
whose stable key is not stored yet.
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fabkit.errors import ExportError, FabkitError, ValidationError

from .sweep_spec import SweepSpec, point_key
from .sweep_store import PointResult, ResultStore, write_csv

log = logging.getLogger(__name__)

ProgressCallback = Callable[[int, int], None]
RESULTS_FILE = "results.sqlite"
#: How long a sweep waits for its ``--scheduler`` to answer before it gives up.
SCHEDULER_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class SweepSummary:
    """What a run did: counts, timing and where the results are."""

    name: str
    total: int
    skipped: int
    evaluated: int
    failed: int
    elapsed_s: float
    results_path: str

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def evaluate_point(
    morphology: str,
    values: dict[str, Any],
    metrics: tuple[str, ...],
    options: dict[str, Any],
    key: str,
    index: int,
    plugins: dict[str, str] | None = None,
) -> PointResult:
    """Build one design and compute its metrics (runs in a worker process)."""
    from fabkit.actuators import get_morphology

    from .metrics import get_metric

    start = time.perf_counter()
    try:
        params = get_morphology(morphology).params_class.from_mapping(values)
        actuator = get_morphology(morphology).build(params)
        out = {name: float(get_metric(name, plugins)(actuator, options)) for name in metrics}
        status, message = "ok", None
    except ValidationError as exc:
        out, status, message = {}, "invalid", str(exc)
    except FabkitError as exc:
        out, status, message = {}, "error", f"{type(exc).__name__}: {exc}"
    return PointResult(key, index, values, status, out, message, time.perf_counter() - start)


def spec_fingerprint(spec: SweepSpec, points: list[dict[str, Any]]) -> str:
    text = json.dumps(
        {
            "morphology": spec.base.morphology,
            "points": points,
            "metrics": spec.metrics,
            "options": spec.metric_options,
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()


#: A Dask scheduler address: protocol, host (name, IPv4 or bracketed IPv6) and port.
_SCHEDULER = re.compile(r"^[a-z][a-z0-9+]*://(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):\d{1,5}$")


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: ProgressCallback | None = None,
) -> SweepSummary:
    """Run (or resume) a sweep; see the module docstring."""
    if workers < 1:
        raise ValidationError(
            f"workers = {workers}: must be at least 1", parameter="workers", value=workers
        )
    if scheduler is not None and not _SCHEDULER.match(scheduler):
        raise ValidationError(
            f"scheduler = {scheduler!r}: must be a Dask scheduler address PROTOCOL://HOST:PORT, "
            "e.g. tcp://10.0.0.5:8786",
            parameter="scheduler",
            value=scheduler,
        )
    if resume and force:
        raise ValidationError(
            "resume and force: --resume keeps the stored results, --force discards them; pass one",
            parameter="force",
            value=True,
        )
    points = spec.validate()
    path = Path(out_dir) / RESULTS_FILE
    if path.exists() and not (resume or force):
        raise ExportError(
            f"{path} exists; pass --resume to finish it or --force to restart",
            hint="--resume runs only the points that are missing",
        )
    if path.exists() and force:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)
    fresh = not path.exists()
    new_dir = not path.parent.exists()
    fingerprint = spec_fingerprint(spec, points)
    start = time.perf_counter()
    try:
        summary = _run(spec, points, path, fingerprint, scheduler, workers, progress, start)
    except BaseException:
        if fresh:
            _discard_if_empty(path)  # a sweep that stored nothing leaves nothing to resume
        if new_dir and path.parent.is_dir() and not any(path.parent.iterdir()):
            path.parent.rmdir()  # nor an empty --out folder it made
        raise
    return summary


def _discard_if_empty(path: Path) -> None:
    """Remove a results file (and its WAL files) that holds no point."""
    try:
        with ResultStore(path) as store:
            empty = not store.done_keys()
    except (FabkitError, OSError):  # the original error is the one to report
        return
    if empty:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)


def _run(spec, points, path, fingerprint, scheduler, workers, progress, start) -> SweepSummary:
    with ResultStore(path) as store:
        stored = store.get_meta("fingerprint")
        if stored is not None and stored != fingerprint:
            raise ExportError(
                f"{path} holds results of a different sweep; use another --out "
                "or --force to restart"
            )
        store.set_meta("fingerprint", fingerprint)
        store.set_meta(
            "spec",
            json.dumps(
                {
                    "name": spec.name,
                    "morphology": spec.base.morphology,
                    "axes": [a.name for a in spec.axes],
                    "metrics": list(spec.metrics),
                }
            ),
        )
        done = store.done_keys()
        jobs = [(point_key(spec.base.morphology, v), i, v) for i, v in enumerate(points)]
        todo = [j for j in jobs if j[0] not in done]
        finished = len(jobs) - len(todo)
        failed = 0
        if progress is not None:
            progress(finished, len(jobs))
        results = (
            _dask(spec, todo, scheduler) if scheduler is not None else _local(spec, todo, workers)
        )
        for result in results:
            store.add(result)
            finished += 1
            failed += result.status != "ok"
            if progress is not None:
                progress(finished, len(jobs))
    return SweepSummary(
        spec.name,
        len(jobs),
        len(jobs) - len(todo),
        len(todo),
        failed,
        time.perf_counter() - start,
        str(path),
    )


def _local(spec: SweepSpec, todo, workers: int) -> Iterator[PointResult]:
    args = [
        (spec.base.morphology, v, spec.metrics, spec.metric_options, k, i, spec.plugins)
        for k, i, v in todo
    ]
    if workers == 1:
        for a in args:
            yield evaluate_point(*a)
        return
    import multiprocessing

    counter = multiprocessing.get_context().Value("i", 0)
    with ProcessPoolExecutor(
        max_workers=workers, initializer=_pin_worker, initargs=(counter,)
    ) as pool:
        futures = [pool.submit(evaluate_point, *a) for a in args]
        for future in as_completed(futures):
            yield future.result()


def _pin_worker(counter) -> None:
    """Give each worker process its own core when there are enough of them.

    The geometry kernel already spreads one boolean over several threads; with as many worker
    processes as cores that oversubscribes the machine, so each worker keeps to one core.
    """
    import os

    if not hasattr(os, "sched_setaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    with counter.get_lock():
        index = counter.value
        counter.value += 1
    os.sched_setaffinity(0, {cores[index % len(cores)]})


def _dask(spec: SweepSpec, todo, scheduler: str) -> Iterator[PointResult]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise FabkitError(
            "--scheduler needs Dask: pip install 'fabkit[dask]' (dask[distributed])"
        ) from exc
    try:
        client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
    except (OSError, TimeoutError) as exc:  # nothing listening, or it never answered
        raise ValidationError(
            f"scheduler = {scheduler!r}: cannot connect to a Dask scheduler within "
            f"{SCHEDULER_TIMEOUT_S:g} s ({exc})",
            parameter="scheduler",
            value=scheduler,
            hint="start one with `dask scheduler` (and workers with `dask worker ADDRESS`)",
        ) from exc
    with client:
        futures = [
            client.submit(
                evaluate_point,
                spec.base.morphology,
                v,
                spec.metrics,
                spec.metric_options,
                k,
                i,
                spec.plugins,
                pure=False,
            )
            for k, i, v in todo
        ]
        for future in dask_completed(futures):
            yield future.result()


def export_csv(out_dir: str | Path, *, force: bool = False) -> Path:
    """Write ``results.csv`` beside the SQLite store (atomically)."""
    from fabkit.meshio import write_atomic

    out = Path(out_dir)
    with ResultStore(out / RESULTS_FILE) as store:
        meta = json.loads(store.get_meta("spec") or "{}")
        data = write_csv(store.results(), meta.get("axes", []), meta.get("metrics", []))
    target = out / "results.csv"
    write_atomic(target, data, force=force)
    return target


def pareto_front(points: list[tuple[float, float]], maximize: tuple[bool, bool]) -> list[int]:
    """Indices of the non-dominated points for two objectives (each maximised or minimised)."""
    sign = [1.0 if m else -1.0 for m in maximize]
    front = []
    for i, (a, b) in enumerate(points):
        ai, bi = sign[0] * a, sign[1] * b
        dominated = any(
            (sign[0] * c >= ai and sign[1] * d >= bi) and (sign[0] * c > ai or sign[1] * d > bi)
            for j, (c, d) in enumerate(points)
            if j != i
        )
        if not dominated:
            front.append(i)
    return front


def plot_results(
    out_dir: str | Path, *, x_metric: str | None = None, y_metric: str | None = None
) -> bytes:
    """PNG: each metric versus the first swept parameter, and a Pareto front of two metrics
    (the first two metrics by default; the first is maximised, the second minimised)."""
    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    with ResultStore(Path(out_dir) / RESULTS_FILE) as store:
        meta = json.loads(store.get_meta("spec") or "{}")
        ok = [r for r in store.results() if r.status == "ok"]
    axes, metrics = meta.get("axes", []), meta.get("metrics", [])
    if not ok or not metrics or not axes:
        raise FabkitError("no successful sweep points to plot")
    fig, panels = plt.subplots(
        1, len(metrics) + (len(metrics) > 1), figsize=(4 * (len(metrics) + 1), 3.4), squeeze=False
    )
    first = axes[0]
    for ax, m in zip(panels[0], metrics, strict=False):
        ax.scatter([r.params[first] for r in ok], [r.metrics[m] for r in ok], s=14)
        ax.set_xlabel(first)
        ax.set_ylabel(m)
    if len(metrics) > 1:
        xm, ym = x_metric or metrics[0], y_metric or metrics[1]
        pts = [(r.metrics[xm], r.metrics[ym]) for r in ok]
        front = sorted(pareto_front(pts, (True, False)), key=lambda i: pts[i][0])
        ax = panels[0][-1]
        ax.scatter(*zip(*pts, strict=True), s=12, color="0.6", label="points")
        ax.plot(
            [pts[i][0] for i in front],
            [pts[i][1] for i in front],
            "o-",
            color="C3",
            label="Pareto front",
        )
        ax.set_xlabel(f"{xm} (max)")
        ax.set_ylabel(f"{ym} (min)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()
