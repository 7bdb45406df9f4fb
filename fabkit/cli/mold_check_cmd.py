"""``fabkit mold check DIR``: re-run the verification on a written mold set."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json


@click.command("check")
@click.argument("directory", type=click.Path(exists=True, file_okay=False))
@json_option
def check(directory: str, as_json: bool) -> None:
    """Re-read DIR (manifest.json and STLs) and run the nine mold checks on every pour (a later
    pour in a mold of its own, e.g. the endplates, as POUR:CHECK); exit 2 on failure."""
    from fabkit.molds.export import load_and_check

    report = load_and_check(directory)
    if as_json:
        emit_json(report.to_dict())
    else:
        for c in report.checks:
            click.echo(f"{'ok  ' if c.passed else 'FAIL'} {c.name:<22} {c.message}")
        for w in report.warnings:
            click.echo(f"warn {w['code']:<22} {w['message']}")
    unreadable = [w["file"] for w in report.warnings if w["code"] in ("mesh", "sha256")]
    if unreadable and report.failures:
        # a broken or edited file, not a broken design: say which, before any generic remedy
        from fabkit.molds.verify import MoldCheckError

        raise MoldCheckError(
            f"{directory}: {len(report.failures)} checks failed on files that are not as written "
            f"({', '.join(sorted(set(unreadable)))})",
            report,
            "re-export the mold set (fabkit mold export, or fabkit build --force)",
            overrides=True,
        )
    report.raise_for_failures(directory, hint="add --json to list every check's value and limit")
