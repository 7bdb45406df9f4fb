"""Parameter dataclasses with declared units, bounds and docs, and cross-field rules.

A morphology declares ``@dataclass(frozen=True) class RibbedParams(Params)`` whose fields are
made with :func:`param`. Construction validates every field against its bounds, then the
cross-field :meth:`Params.rules`, before any geometry is built. :meth:`Params.from_mapping`
rejects unknown keys with a did-you-mean and accepts values with units (``"2.8mm"``).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

from fabkit.errors import ValidationError
from fabkit.suggest import did_you_mean
from fabkit.units import parse_quantity


@dataclass(frozen=True)
class ParamSpec:
    """What a field is: unit, inclusive bounds, kind and a one-line doc."""

    unit: str
    lo: float | None
    hi: float | None
    doc: str
    kind: type = float
    choices: tuple[str, ...] | None = None


def whole_number(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int when it is a whole number (Python's or numpy's, not a bool) of at
    least ``minimum``; else a ValidationError naming ``name``, the value and the rule."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValidationError(
            f"{name} = {value!r}: must be a whole number >= {minimum}",
            parameter=name,
            value=value,
        )
    return int(value)


def finite_number(
    name: str,
    value: Any,
    *,
    above: float | None = None,
    at_least: float | None = None,
    unit: str = "",
) -> float:
    """``value`` as a float when it is a real finite number (Python's or numpy's, not a bool,
    an array or text), greater than ``above`` and at least ``at_least`` where given; else a
    ValidationError naming ``name``, the value and the rule (``unit`` is named with it)."""
    ok = (
        not isinstance(value, bool)
        and isinstance(value, numbers.Real)
        and math.isfinite(value)
        and (above is None or value > above)
        and (at_least is None or value >= at_least)
    )
    if not ok:
        bounds = ((">", above), (">=", at_least))
        rule = "".join(f" {op} {bound:g}" for op, bound in bounds if bound is not None)
        raise ValidationError(
            f"{name} = {value!r}: must be a finite number{rule}{f' ({unit})' if unit else ''}",
            parameter=name,
            value=value,
        )
    return float(value)


def _check_material(label: str, value: str) -> None:
    """A ``material`` / ``*_material`` field names a material of the database."""
    from fabkit.materials import get_material

    try:
        get_material(value)
    except ValidationError as exc:
        raise ValidationError(
            f"{label} = {value!r}: {exc}", parameter=label, value=value, hint=exc.hint
        ) from None


def param(
    default: Any,
    unit: str = "",
    *,
    lo: float | None = None,
    hi: float | None = None,
    doc: str = "",
    kind: type = float,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with a :class:`ParamSpec` in its metadata."""
    spec = ParamSpec(unit=unit, lo=lo, hi=hi, doc=doc, kind=kind, choices=choices)
    return dataclasses.field(default=default, metadata={"spec": spec})


@dataclass(frozen=True)
class Params:
    """Base of all parameter sets. Subclasses set ``prefix`` (used in error messages)."""

    prefix: ClassVar[str] = "params"

    def __post_init__(self) -> None:
        for name, spec in self.specs().items():
            object.__setattr__(self, name, self._check_field(name, spec, getattr(self, name)))
        for problem in self.rules():
            raise problem

    # ---- declared data ------------------------------------------------------------------
    @classmethod
    def specs(cls) -> dict[str, ParamSpec]:
        """Field name -> :class:`ParamSpec`, in declaration order."""
        return {f.name: f.metadata["spec"] for f in dataclasses.fields(cls) if "spec" in f.metadata}

    def rules(self) -> Iterator[ValidationError]:
        """Cross-field rules; yield a :class:`ValidationError` for each broken one."""
        return iter(())

    def fail(self, name: str, rule: str, hint: str | None = None) -> ValidationError:
        """A ValidationError whose message names the parameter, its value and the rule (and
        ``hint``, what would satisfy it)."""
        value = getattr(self, name)
        return ValidationError(
            f"{self.prefix}.{name} = {_fmt(value)}: {rule}",
            parameter=f"{self.prefix}.{name}",
            value=value,
            hint=hint,
        )

    def _check_field(self, name: str, spec: ParamSpec, value: Any) -> Any:
        label = f"{self.prefix}.{name}"
        unit = f" {spec.unit}" if spec.unit else ""
        if spec.choices is not None:
            if value not in spec.choices:
                options = ", ".join(repr(c) for c in spec.choices)
                raise ValidationError(
                    f"{label} = {value!r}: must be one of {options}"
                    f"{did_you_mean(str(value), spec.choices)}",
                    parameter=label,
                    value=value,
                )
            return value
        if spec.kind is str:
            if not isinstance(value, str):
                raise ValidationError(
                    f"{label} = {value!r}: must be text", parameter=label, value=value
                )
            if name == "material" or name.endswith("_material"):
                _check_material(label, value)
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValidationError(
                f"{label} = {value!r}: must be a number{unit}", parameter=label, value=value
            )
        if not math.isfinite(float(value)):
            raise ValidationError(
                f"{label} = {value}: must be finite", parameter=label, value=value
            )
        if spec.kind is int:
            if float(value) != int(value):
                raise ValidationError(
                    f"{label} = {value!r}: must be a whole number", parameter=label, value=value
                )
            value = int(value)
        else:
            value = float(value)
        if spec.lo is not None and value < spec.lo:
            raise ValidationError(
                f"{label} = {_fmt(value)}{unit}: must be at least {_fmt(spec.lo)}{unit}",
                parameter=label,
                value=value,
            )
        if spec.hi is not None and value > spec.hi:
            raise ValidationError(
                f"{label} = {_fmt(value)}{unit}: must be at most {_fmt(spec.hi)}{unit}",
                parameter=label,
                value=value,
            )
        return value

    # ---- mapping round trip -------------------------------------------------------------
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Self:
        """Strict construction: unknown keys are errors; text values may carry units."""
        specs = cls.specs()
        kwargs: dict[str, Any] = {}
        for key, raw in data.items():
            if key not in specs:
                raise ValidationError(
                    f"{cls.prefix}: unknown parameter '{key}'{did_you_mean(key, specs)}",
                    parameter=f"{cls.prefix}.{key}",
                    value=raw,
                    hint=f"known parameters: {', '.join(specs)}",
                )
            kwargs[key] = cls._coerce(key, specs[key], raw)
        return cls(**kwargs)

    @classmethod
    def _coerce(cls, key: str, spec: ParamSpec, raw: Any) -> Any:
        if spec.kind is str or spec.choices is not None:
            return raw
        if isinstance(raw, str):
            value = parse_quantity(raw, spec.unit or "", parameter=f"{cls.prefix}.{key}")
            return value
        return raw

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of field values; ``type(p).from_mapping(p.to_dict()) == p``."""
        return {name: getattr(self, name) for name in self.specs()}

    def replace(self, **changes: Any) -> Self:
        """A validated copy with some fields changed."""
        return type(self).from_mapping({**self.to_dict(), **changes})

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Field table for docs and ``--help``: name, default, unit, bounds, doc."""
        rows = []
        for f in dataclasses.fields(cls):
            if "spec" not in f.metadata:
                continue
            spec: ParamSpec = f.metadata["spec"]
            rows.append(
                {
                    "name": f.name,
                    "default": f.default,
                    "unit": spec.unit,
                    "min": spec.lo,
                    "max": spec.hi,
                    "choices": list(spec.choices) if spec.choices else None,
                    "doc": spec.doc,
                }
            )
        return rows


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)
