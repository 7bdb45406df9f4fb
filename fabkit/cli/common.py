"""Options and helpers shared by CLI commands."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import click

from fabkit.errors import ValidationError


class FiniteFloat(click.ParamType):
    """A finite number, optionally in ``[lo, hi]`` (click's FloatRange lets NaN through); with
    ``unit`` a value may carry a unit of its kind (``10m``, ``1km``), converted to ``unit``."""

    name = "number"

    def __init__(
        self, lo: float | None = None, hi: float | None = None, unit: str | None = None
    ) -> None:
        self.lo, self.hi, self.unit = lo, hi, unit

    def convert(self, value, param, ctx):
        import math

        if self.unit is not None and isinstance(value, str):
            from fabkit.units import parse_quantity

            try:
                number = parse_quantity(value, self.unit, parameter=value)
            except ValidationError as exc:
                self.fail(str(exc).partition(": ")[2] or str(exc), param, ctx)
        else:
            try:
                number = float(value)
            except (TypeError, ValueError):
                self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r}: must be a finite number", param, ctx)
        if (self.lo is not None and number < self.lo) or (self.hi is not None and number > self.hi):
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            self.fail(f"{value!r}: must be in [{lo}, {hi}]", param, ctx)
        return number


@contextmanager
def options_named(names: dict[str, str]) -> Iterator[None]:
    """Name the command-line option in a ValidationError of the library parameter it sets
    (``names``: parameter -> option): ``--elements: fem.elements = 0: must be at least 1``."""
    try:
        yield
    except ValidationError as exc:
        option = names.get(exc.parameter or "")
        if option is None:
            raise
        text = str(exc)
        # a message that opens with the bare parameter name takes the option's in its place
        # (``steps: depth -1 m`` -> ``--steps: depth -1 m``, not ``--steps: steps: ...``)
        own = exc.parameter or ""
        doubled = text.startswith(f"{own}:")
        text = option + text[len(own) :] if doubled else f"{option}: {text}"
        raise ValidationError(text, parameter=option, value=exc.value, hint=exc.hint) from exc


def _note_json(ctx: click.Context, _param: click.Parameter, value: bool) -> bool:
    """Record a ``--json`` caller in the shared context object, so an error is JSON too."""
    if value:
        ctx.ensure_object(dict)["json"] = True
    return value


def json_flag(help_text: str = "Print JSON for machines."):
    """The ``--json`` flag (``as_json``); errors are then also printed as JSON on stdout."""
    return click.option("--json", "as_json", is_flag=True, help=help_text, callback=_note_json)


json_option = json_flag()
spec_option = click.option(
    "--spec", "spec_path", type=click.Path(dir_okay=False), help="Design spec TOML file."
)
set_option = click.option(
    "--set",
    "assignments",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a parameter (repeatable); values may carry units.",
)


def resolve_design(
    morphology: str | None,
    spec_path: str | None,
    assignments: tuple[str, ...],
    *,
    mold: bool = False,
):
    """The design named by a morphology and/or a spec file, with ``--set`` overrides applied
    (``mold.KEY=VALUE`` ones to its mold features with ``mold``, where molds are made)."""
    from fabkit import spec

    if spec_path is not None:
        design = spec.load(spec_path)
        if morphology is not None and morphology != design.morphology:
            raise ValidationError(
                f"{spec_path} describes a {design.morphology} design, not {morphology}",
                parameter="MORPH",
                value=morphology,
            )
    elif morphology is not None:
        design = spec.design_for(morphology)
    else:
        raise ValidationError("name a morphology or pass --spec FILE", parameter="MORPH")
    return design.with_overrides(assignments, mold=mold)
