"""``fabkit mold check DIR``: re-run the verification on a written mold set."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json


@click.command("check")
@click.argument("directory", type=click.Path(exists=True, file_okay=False))
@click.option(
    "--min-print-width",
    "min_print_width",
    metavar="WIDTH",
    help="Narrowest wall the printer makes, for the printability report (e.g. 0.4mm; 0 skips "
    "it). Default: the set's mold.min_print_width.",
)
@json_option
def check(directory: str, min_print_width: str | None, as_json: bool) -> None:
    """Re-read DIR (manifest.json and STLs) and run the nine mold checks on every pour (a later
    pour in a mold of its own, e.g. the endplates, as POUR:CHECK); exit 2 on failure.

    The printed parts' narrow ridges are reported as `build` and `mold export` report them
    (warnings, not checks)."""
    from fabkit.molds.export import check_mold_set, load_mold_set
    from fabkit.molds.printability import printability_warnings
    from fabkit.molds.verify import MoldCheckError

    width = None if min_print_width is None else _print_width(min_print_width)
    ms, file_warnings = load_mold_set(directory)
    report = check_mold_set(ms, file_warnings)
    narrow = printability_warnings(ms, width)  # an unreadable part is empty: nothing to say
    if not as_json:
        _echo_report(report, narrow)
    try:
        _raise_for_failures(directory, report)
    except MoldCheckError as exc:
        # --json: the error object alone (it carries the report), so stdout stays one object
        exc.details = {"printability": narrow}
        raise
    if as_json:
        emit_json({**report.to_dict(), "printability": narrow})


def _echo_report(report, narrow: list[dict]) -> None:
    for c in report.checks:
        click.echo(f"{'ok  ' if c.passed else 'FAIL'} {c.name:<22} {c.message}")
    for w in [*report.warnings, *narrow]:
        click.echo(f"warn {w['code']:<22} {w['message']}")


def _raise_for_failures(directory: str, report) -> None:
    """MoldCheckError when a check failed, naming the edited files where there are some."""
    from fabkit.molds.verify import MoldCheckError

    unreadable = [w["file"] for w in report.warnings if w["code"] in ("mesh", "sha256")]
    if unreadable and report.failures:
        # a broken or edited file, not a broken design: say which, before any generic remedy
        raise MoldCheckError(
            f"{directory}: {len(report.failures)} checks failed on files that are not as written "
            f"({', '.join(sorted(set(unreadable)))})",
            report,
            "re-export the mold set (fabkit mold export, or fabkit build --force)",
            overrides=True,
        )
    report.raise_for_failures(directory, hint="add --json to list every check's value and limit")


def _print_width(text: str) -> float:
    from fabkit.errors import ValidationError
    from fabkit.units import parse_quantity

    width = parse_quantity(text, "mm", parameter="--min-print-width")
    if not width >= 0 or width == float("inf"):
        raise ValidationError(
            f"--min-print-width = {text!r}: must be a finite width >= 0 (0 skips the report)",
            parameter="--min-print-width",
            value=text,
        )
    return width
