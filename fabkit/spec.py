"""Design specs: a TOML file naming a morphology, its parameters and materials.

```toml
[design]
name = "pleated-gripper"
morphology = "pleated"

[params]
pleat_count = 10
length = "107.5mm"
body_material = "mold-star-15"

[mold]            # optional: mold features (fabkit.molds.features.MoldFeatures)
wall = "4mm"
```

Errors name the file and, where it can be found, the line. ``--set key=value`` overrides any
parameter after loading, ``--set mold.key=value`` a mold feature (where molds are made).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fabkit.errors import SpecError, ValidationError
from fabkit.suggest import did_you_mean

_TOP_LEVEL = ("design", "params", "mold")
#: ``--set`` keys with this prefix set mold features (``mold.wall=4mm``), others the design.
MOLD_PREFIX = "mold."
_DESIGN_KEYS = ("name", "morphology", "process", "notes")


@dataclass(frozen=True)
class Design:
    """A named design: morphology plus the raw parameter mapping (validated on :meth:`params`)
    and the raw mold features of its ``[mold]`` table (validated on :meth:`features`)."""

    name: str
    morphology: str
    values: Mapping[str, Any] = field(default_factory=dict)
    process: str | None = None
    source: str | None = None
    mold: Mapping[str, Any] = field(default_factory=dict)

    def params(self):
        """The morphology's validated ``Params`` (raises ValidationError naming the culprit)."""
        from fabkit.actuators import get_morphology

        return self._validated(get_morphology(self.morphology).params_class, self.values)

    def features(self):
        """The validated ``MoldFeatures`` of the ``[mold]`` table (defaults where it is silent)."""
        from fabkit.molds.features import MoldFeatures

        return self._validated(MoldFeatures, self.mold)

    def _validated(self, cls, values: Mapping[str, Any]):
        try:
            return cls.from_mapping(values)
        except ValidationError as exc:
            if self.source is None:
                raise
            key = (exc.parameter or "").split(".")[-1]
            raise SpecError(
                str(exc),
                path=self.source,
                line=_line_of(self.source, key),
                parameter=exc.parameter,
                value=exc.value,
                hint=exc.hint,
            ) from exc

    def with_overrides(self, assignments: Iterable[str], *, mold: bool = False) -> Design:
        """A copy with ``key=value`` assignments applied to the parameters; with ``mold``,
        ``mold.key=value`` ones go to the mold features (else they name an unknown parameter)."""
        values, features = dict(self.values), dict(self.mold)
        for text in assignments:
            key, value = parse_assignment(text)
            if mold and key.startswith(MOLD_PREFIX):
                features[key[len(MOLD_PREFIX) :]] = value
            else:
                values[key] = value
        return Design(self.name, self.morphology, values, self.process, self.source, mold=features)

    def to_toml(self) -> str:
        """The spec as TOML text (round-trips through :func:`loads`)."""
        lines = [
            "[design]",
            f"name = {_toml_value(self.name)}",
            f"morphology = {_toml_value(self.morphology)}",
        ]
        if self.process is not None:
            lines.append(f"process = {_toml_value(self.process)}")
        lines += ["", "[params]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in self.values.items()]
        if self.mold:
            lines += ["", "[mold]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in self.mold.items()]
        return "\n".join(lines) + "\n"


def default_design() -> Design:
    """The built-in default: the thesis' pleated gripper (Table 3.1, made by lost wax)."""
    return Design("pleated-gripper", "pleated", {}, process="lost-wax")


def design_for(morphology: str, values: Mapping[str, Any] | None = None) -> Design:
    """A design of ``morphology`` with default parameters (optionally some given)."""
    from fabkit.actuators import get_morphology

    get_morphology(morphology)
    return Design(morphology, morphology, dict(values or {}))


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"channel_count=12"`` -> ``("channel_count", 12)``; numbers parse, units stay text."""
    if "=" not in text:
        raise ValidationError(f"--set {text!r}: expected key=value", parameter="--set", value=text)
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key:
        raise ValidationError(f"--set {text!r}: empty key", parameter="--set", value=text)
    for kind in (int, float):
        try:
            return key, kind(raw)
        except ValueError:
            pass
    return key, raw.strip("\"'")


def load(path: str | Path) -> Design:
    """Read a design spec file."""
    if not str(path):
        raise SpecError("the spec path is empty: give a TOML file", path="''")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"cannot read spec: {exc.strerror}", path=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise SpecError(
            f"not UTF-8 text (byte {exc.start}): not a TOML spec", path=str(path)
        ) from exc
    return loads(text, source=str(path))


def loads(text: str, source: str | None = None) -> Design:
    """Parse spec text; ``source`` names the file in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        raise SpecError(
            f"not valid TOML: {exc}", path=source, line=int(match.group(1)) if match else None
        ) from exc
    for key in data:
        if key not in _TOP_LEVEL:
            raise SpecError(
                f"unknown table [{key}]{did_you_mean(key, _TOP_LEVEL)}",
                path=source,
                line=_line_of_text(text, key, table=True),
            )
    design = data.get("design")
    if not isinstance(design, dict):
        raise SpecError("missing [design] table with a morphology", path=source)
    for key in design:
        if key not in _DESIGN_KEYS:
            raise SpecError(
                f"[design] has unknown key '{key}'{did_you_mean(key, _DESIGN_KEYS)}",
                path=source,
                line=_line_of_text(text, key),
            )
    from fabkit.actuators import REGISTRY, get_morphology

    morphology = design.get("morphology")
    if not isinstance(morphology, str):
        names = " | ".join(f'"{n}"' for n in REGISTRY)
        raise SpecError(
            f"[design] needs morphology = {names}"
            + ("" if morphology is None else f", not {morphology!r}"),
            path=source,
            line=_line_of_text(text, "morphology") if morphology is not None else None,
        )
    for key in ("name", "process", "notes"):
        if key in design and not isinstance(design[key], str):
            raise SpecError(
                f"[design] {key} = {design[key]!r}: must be text (a quoted TOML string)",
                path=source,
                line=_line_of_text(text, key),
            )

    try:
        get_morphology(morphology)
    except ValidationError as exc:
        raise SpecError(str(exc), path=source, line=_line_of_text(text, "morphology")) from exc
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise SpecError("[params] must be a table", path=source)
    mold = data.get("mold", {})
    if not isinstance(mold, dict):
        raise SpecError("[mold] must be a table of mold features", path=source)
    name = design.get("name", morphology)
    return Design(str(name), morphology, params, design.get("process"), source, mold=mold)


def _line_of(path: str, key: str) -> int | None:
    try:
        return _line_of_text(Path(path).read_text(encoding="utf-8"), key)
    except OSError:
        return None


def _line_of_text(text: str, key: str, table: bool = False) -> int | None:
    if not key:
        return None
    pattern = rf"^\s*\[{re.escape(key)}\]" if table else rf"^\s*{re.escape(key)}\s*="
    for number, line in enumerate(text.splitlines(), start=1):
        if re.match(pattern, line):
            return number
    return None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    escaped = str(value).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'
