"""Units: the one place where fabkit converts between geometry (mm) and physics (SI).

Geometry and meshes are in millimetres; analysis and control are in SI. Text values may carry a
unit (``"60kPa"``, ``"2.8mm"``, ``"0.31 ml"``); :func:`parse_quantity` turns them into the unit a
parameter declares.
"""

from __future__ import annotations

import math
import re

from fabkit.errors import ValidationError

MM_PER_M = 1000.0
MM3_PER_ML = 1000.0
M3_PER_MM3 = 1e-9

# unit symbol -> (dimension, factor to the SI base of that dimension)
_UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "cm": ("length", 1e-2),
    "mm": ("length", 1e-3),
    "um": ("length", 1e-6),
    "in": ("length", 0.0254),
    "pa": ("pressure", 1.0),
    "kpa": ("pressure", 1e3),
    "mpa": ("pressure", 1e6),
    "bar": ("pressure", 1e5),
    "psi": ("pressure", 6894.757293168),
    "m3": ("volume", 1.0),
    "l": ("volume", 1e-3),
    "ml": ("volume", 1e-6),
    "cm3": ("volume", 1e-6),
    "mm3": ("volume", 1e-9),
    "rad": ("angle", 1.0),
    "deg": ("angle", 3.141592653589793 / 180.0),
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "min": ("time", 60.0),
    "h": ("time", 3600.0),
    "kg": ("mass", 1.0),
    "g": ("mass", 1e-3),
    "n": ("force", 1.0),
    "hz": ("frequency", 1.0),
    "khz": ("frequency", 1e3),
    "m/s": ("velocity", 1.0),
    "cm/s": ("velocity", 1e-2),
    "mm/s": ("velocity", 1e-3),
    "db": ("level", 1.0),  # decibels are read as given: a level, not a factor
    "%": ("dimensionless", 1e-2),
    "rad/s": ("frequency", 1.0 / (2.0 * 3.141592653589793)),  # angular: 1 Hz = 2 pi rad/s
    "": ("dimensionless", 1.0),
}

#: How messages spell a unit symbol (the table's keys are lower case).
_SPELLING = {"pa": "Pa", "kpa": "kPa", "mpa": "MPa", "n": "N", "hz": "Hz", "khz": "kHz", "db": "dB"}

#: The unit an error suggests for a bare number, by the unit it is parsed into.
_EXAMPLE_UNIT = {"m": "mm", "pa": "kPa"}

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z0-9/%]*)\s*$")


def _spelled(unit: str) -> str:
    """``unit`` as a message shows it (``"kpa"`` -> ``"kPa"``)."""
    return _SPELLING.get(unit.lower(), unit)


def _example(unit: str) -> str:
    """The unit a message suggests for a value parsed into ``unit`` (mm for lengths)."""
    return _EXAMPLE_UNIT.get(unit.lower(), _spelled(unit))


def dimension_of(unit: str) -> str:
    """The physical dimension of a unit symbol (``"mm"`` -> ``"length"``)."""
    try:
        return _UNITS[unit.lower()][0]
    except KeyError:
        raise ValidationError(f"unknown unit '{unit}'", parameter="unit", value=unit) from None


def convert(value: float, from_unit: str, to_unit: str) -> float:
    """Convert ``value`` between two units of the same dimension."""
    dim_a, fa = _UNITS[from_unit.lower()]
    dim_b, fb = _UNITS[to_unit.lower()]
    if dim_a != dim_b:
        raise ValidationError(
            f"cannot convert {from_unit} ({dim_a}) to {to_unit} ({dim_b})",
            parameter="unit",
            value=from_unit,
        )
    return value * fa / fb


def parse_quantity(
    text: str | float | int,
    unit: str,
    *,
    parameter: str = "value",
    positive: bool = False,
    unit_required: bool = False,
) -> float:
    """Parse ``text`` into a float in ``unit``; a bare number is taken to be in ``unit`` already
    (``unit_required``: refused instead, where a bare number is easily meant in another unit,
    such as 2.8 for a 2.8 mm channel). ``positive``: refuse anything but a finite value > 0,
    naming ``parameter`` and ``text``.

    >>> parse_quantity("60kPa", "pa")
    60000.0
    >>> parse_quantity("2.8mm", "mm")
    2.8
    """
    match = None if isinstance(text, int | float) else _NUMBER.match(str(text))
    if unit_required and (isinstance(text, int | float) or (match and match.group(2) == "")):
        raise ValidationError(
            f"{parameter} = {text!r}: give the unit, e.g. '{text}{_example(unit)}'",
            parameter=parameter,
            value=text,
        )
    value = _parse_quantity(text, unit, parameter=parameter)
    if positive and not (math.isfinite(value) and value > 0):
        raise ValidationError(
            f"{parameter} = {text!r}: must be > 0", parameter=parameter, value=text
        )
    return value


def _parse_quantity(text: str | float | int, unit: str, *, parameter: str) -> float:
    if isinstance(text, bool):
        raise ValidationError(f"{parameter} = {text!r}: expected a number", parameter=parameter)
    if isinstance(text, int | float):
        return float(text)
    match = _NUMBER.match(str(text))
    if match is None:
        raise ValidationError(
            f"{parameter} = {text!r}: expected a finite number with an optional unit, such as "
            f"'2.8{_example(unit)}'",
            parameter=parameter,
            value=text,
        )
    number, given = float(match.group(1)), match.group(2)
    if not math.isfinite(number):
        raise ValidationError(
            f"{parameter} = {text!r}: the number is too large to be finite",
            parameter=parameter,
            value=text,
        )
    if given == "":
        return number
    if given.lower() not in _UNITS:
        raise ValidationError(
            f"{parameter} = {text!r}: unknown unit '{given}'", parameter=parameter, value=text
        )
    try:
        converted = convert(number, given, unit)
    except ValidationError:
        kind = _UNITS[unit.lower()][0]
        if kind == "dimensionless":
            rule = f"takes no unit ('{given}' given): it is a plain number"
        else:
            article = "an" if kind[0] in "aeiou" else "a"
            rule = f"is not {article} {kind} (want e.g. {_example(unit)})"
            rule = f"unit '{given}' {rule}"
        raise ValidationError(
            f"{parameter} = {text!r}: {rule}", parameter=parameter, value=text
        ) from None
    if not math.isfinite(converted):
        raise ValidationError(
            f"{parameter} = {text!r}: too large to be finite in {_spelled(unit)}",
            parameter=parameter,
            value=text,
        )
    return converted


def mm_to_m(value):
    """Millimetres to metres (scalars or arrays)."""
    return value / MM_PER_M


def m_to_mm(value):
    """Metres to millimetres (scalars or arrays)."""
    return value * MM_PER_M


def mm3_to_ml(value):
    """Cubic millimetres to millilitres."""
    return value / MM3_PER_ML


def mm3_to_m3(value):
    """Cubic millimetres to cubic metres."""
    return value * M3_PER_MM3
