"""``fabkit sweep SPEC --out DIR``: run or resume a design sweep."""

from __future__ import annotations

from pathlib import Path

import click

from fabkit.cli.common import json_option, options_named
from fabkit.cli.output import emit_json


@click.command()
@click.argument("spec_path", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option("--workers", type=int, default=1, show_default=True, help="Local processes.")
@click.option(
    "--scheduler",
    default=None,
    metavar="tcp://HOST:PORT",
    help="Run on a Dask cluster (needs dask[distributed]).",
)
@click.option("--resume", is_flag=True, help="Run only the points that are not stored yet.")
@click.option("--force", is_flag=True, help="Discard existing results and start again.")
@click.option(
    "--plot/--no-plot",
    default=True,
    show_default=True,
    help="Write sweep.png (metrics versus parameter, Pareto front).",
)
@json_option
def sweep(spec_path, out_dir, workers, scheduler, resume, force, plot, as_json) -> None:
    """Evaluate the metrics of SPEC's points into DIR/results.sqlite (and results.csv)."""
    from fabkit.analysis.sweep import export_csv, plot_results, run_sweep
    from fabkit.analysis.sweep_spec import load_sweep
    from fabkit.cli.output import progress_bar
    from fabkit.meshio import write_atomic
    from fabkit.molds.metrics import SWEEP_METRICS

    spec = load_sweep(spec_path, plugins=SWEEP_METRICS)
    _refuse_foreign_outputs(Path(out_dir), force, plot)
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task(f"sweep {spec.name}", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        with options_named({"workers": "--workers"}):
            summary = run_sweep(
                spec,
                out_dir,
                workers=workers,
                scheduler=scheduler,
                resume=resume,
                force=force,
                progress=progress,
            )
    csv_path = export_csv(out_dir, force=True)
    data = summary.to_dict()
    data["csv_path"] = str(csv_path)
    png = Path(out_dir) / "sweep.png"
    if plot and summary.total - summary.failed > 0:
        write_atomic(png, plot_results(out_dir), force=True)
        data["plot_path"] = str(png)
    elif force and png.exists():
        png.unlink()  # the plot of the results --force replaced: it would show the old ones
    if as_json:
        emit_json(data)
        return
    click.echo(
        f"sweep {summary.name}: {summary.evaluated} evaluated, {summary.skipped} already "
        f"stored, {summary.failed} failed, {summary.elapsed_s:.1f} s"
    )
    click.echo(f"  results: {summary.results_path}  ({csv_path.name})")


def _refuse_foreign_outputs(out: Path, force: bool, plot: bool) -> None:
    """results.csv and sweep.png are rewritten from results.sqlite after every run; where there
    is no results.sqlite yet, files of those names are not this sweep's and need --force."""
    from fabkit.analysis.sweep import RESULTS_FILE
    from fabkit.errors import ExportError

    if force or (out / RESULTS_FILE).exists():
        return
    names = ["results.csv", *(["sweep.png"] if plot else [])]
    clash = [out / n for n in names if (out / n).exists()]
    if clash:
        raise ExportError(
            f"{', '.join(map(str, clash))} exist{'s' if len(clash) == 1 else ''} without a "
            f"{RESULTS_FILE} beside {'it' if len(clash) == 1 else 'them'}: not this sweep's "
            "output; pass --force to replace, or choose another --out",
        )
