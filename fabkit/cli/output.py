"""Shared CLI output helpers: JSON for machines, plain text for people."""

from __future__ import annotations

import json
import math
from typing import Any

import click


def _default(obj: Any) -> Any:
    try:
        import numpy as np

        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
    except ImportError:  # pragma: no cover - numpy is a hard dependency
        pass
    if isinstance(obj, tuple | set | frozenset):
        return list(obj)
    raise TypeError(f"cannot encode {type(obj).__name__} as JSON")


def strict_json(data: Any) -> Any:
    """``data`` as plain JSON values, with every non-finite number (NaN, inf: a quantity that
    is undefined, such as the turn radius of a straight swim) as ``None``, so the output is
    JSON that every parser reads (``NaN`` is not JSON)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: strict_json(v) for k, v in data.items()}
    if isinstance(data, list | tuple | set | frozenset):
        return [strict_json(v) for v in data]
    if isinstance(data, str | int | bool) or data is None:
        return data
    return strict_json(_default(data))


def emit_json(data: Any) -> None:
    """Print ``data`` as indented, key-sorted, strict JSON on stdout (NaN and inf as null)."""
    click.echo(json.dumps(strict_json(data), indent=2, sort_keys=True, allow_nan=False))


def emit_table(rows: list[tuple[str, str]], title: str | None = None) -> None:
    """Print two-column ``key  value`` rows aligned for people."""
    if title:
        click.echo(title)
    width = max((len(k) for k, _ in rows), default=0)
    for key, value in rows:
        click.echo(f"  {key.ljust(width)}  {value}")


def progress_bar(*, disable: bool = False):
    """A transient rich progress bar on stderr, shown only on a terminal: stdout keeps the
    report alone (no blank line where a bar was), and a log or pipe gets no bar codes."""
    from rich.console import Console
    from rich.progress import Progress

    console = Console(stderr=True)
    return Progress(console=console, transient=True, disable=disable or not console.is_terminal)
