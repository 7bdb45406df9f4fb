"""``fabkit mold processes``: the registered casting processes."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json


@click.command("processes")
@json_option
def processes(as_json: bool) -> None:
    """List the casting processes, the morphologies each can make and whether it is available."""
    from fabkit.molds import REGISTRY

    rows = [
        {
            "name": p.name,
            "section": p.section,
            "accepts": list(p.accepts),
            "available": p.available,
            "summary": p.summary,
        }
        for p in REGISTRY.values()
    ]
    if as_json:
        emit_json(rows)
        return
    accepts = {r["name"]: ", ".join(r["accepts"]).replace("*", "ported designs") for r in rows}
    width = max(len(a) for a in accepts.values())
    for r in rows:
        state = "" if r["available"] else "  (not available yet)"
        click.echo(
            f"{r['name']:<16} thesis {r['section']:<20} {accepts[r['name']]:<{width}}  "
            f"{r['summary']}{state}"
        )
