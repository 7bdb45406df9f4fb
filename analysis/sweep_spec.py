"""Sweep specs: a base design, parameter axes and metrics, expanded into points.

```toml
[sweep]
name = "ribbed-channels"
base = "ribbed"            # a morphology name or a design spec file (relative to this file)
seed = 7                   # for Latin hypercube axes
samples = 16               # Latin hypercube samples (when any axis is "lhs")

[axes]
channel_count = { values = [9, 11, 13] }
channel_width = { grid = ["2.0mm", "3.5mm", 4] }   # start, stop, count (inclusive)
rib_thickness = { lhs = ["1.0mm", "2.5mm"] }        # low, high

[metrics]
names = ["chamber_volume_ml", "mass_g", "min_wall_mm"]
```

Grid and list axes form a Cartesian product; Latin hypercube axes are sampled jointly
(``samples`` rows, seeded) and crossed with that product. Every point is validated against the
morphology's parameter rules before any work starts; invalid points are an error in the spec.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fabkit.errors import SpecError, ValidationError
from fabkit.spec import Design, design_for
from fabkit.spec import load as load_design
from fabkit.suggest import did_you_mean
from fabkit.units import parse_quantity

_SWEEP_KEYS = ("name", "base", "seed", "samples")
_AXIS_KINDS = ("values", "grid", "lhs")


@dataclass(frozen=True)
class Axis:
    """One swept parameter: ``kind`` is values, grid or lhs."""

    name: str
    kind: str
    values: tuple[Any, ...] = ()
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: base design, axes, metrics and options."""

    name: str
    base: Design
    axes: tuple[Axis, ...]
    metrics: tuple[str, ...]
    metric_options: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    samples: int = 8
    source: str | None = None
    plugins: dict[str, str] = field(default_factory=dict)

    def points(self) -> list[dict[str, Any]]:
        """Every point as a parameter mapping (base values overridden by the axes)."""
        fixed = [a for a in self.axes if a.kind != "lhs"]
        lhs = [a for a in self.axes if a.kind == "lhs"]
        grids = [a.values for a in fixed]
        rows: list[dict[str, Any]] = []
        lhs_rows: list[dict[str, Any]] = [{}]
        if lhs:
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=len(lhs), seed=self.seed).random(self.samples)
            lo = np.array([a.low for a in lhs])
            hi = np.array([a.high for a in lhs])
            scaled = qmc.scale(unit, lo, hi)
            lhs_rows = [{a.name: float(v) for a, v in zip(lhs, row, strict=True)} for row in scaled]
        for combo in itertools.product(*grids) if grids else [()]:
            for extra in lhs_rows:
                values = dict(self.base.values)
                values.update({a.name: v for a, v in zip(fixed, combo, strict=True)})
                values.update(extra)
                rows.append(values)
        return rows

    def validate(self) -> list[dict[str, Any]]:
        """Expand and validate every point before any work; return the points."""
        points = self.points()
        for index, values in enumerate(points):
            design = Design(self.base.name, self.base.morphology, values)
            try:
                design.params()
            except ValidationError as exc:
                raise SpecError(
                    f"sweep point {index} ({_short(values, self.axes)}) is invalid: {exc}",
                    path=self.source,
                    parameter=exc.parameter,
                ) from exc
        from .metrics import check_metric_names

        check_metric_names(self.metrics, self.source, self.plugins)
        return points


def point_key(morphology: str, values: dict[str, Any]) -> str:
    """A stable key for a point: hash of the morphology and its sorted parameters."""
    text = json.dumps({"morphology": morphology, "params": values}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_sweep(path: str | Path, plugins: dict[str, str] | None = None) -> SweepSpec:
    """Read and check a sweep spec file (points are validated by :meth:`SweepSpec.validate`).

    ``plugins`` adds metrics by ``name -> "module:function"`` (see :mod:`.metrics`)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"cannot read sweep spec: {exc.strerror}", path=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise SpecError(
            f"not UTF-8 text (byte {exc.start}): not a TOML spec", path=str(path)
        ) from exc
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"not valid TOML: {exc}", path=str(path)) from exc
    return parse_sweep(data, source=str(path), root=path.parent, plugins=plugins)


def parse_sweep(
    data: dict[str, Any],
    source: str | None = None,
    root: Path | None = None,
    plugins: dict[str, str] | None = None,
) -> SweepSpec:
    """Build a :class:`SweepSpec` from parsed TOML data."""
    for key in data:
        if key not in ("sweep", "axes", "metrics"):
            raise SpecError(
                f"unknown table [{key}]{did_you_mean(key, ['sweep', 'axes'])}", path=source
            )
    head = data.get("sweep", {})
    for key in head:
        if key not in _SWEEP_KEYS:
            raise SpecError(
                f"[sweep] unknown key '{key}'{did_you_mean(key, _SWEEP_KEYS)}", path=source
            )
    base_name = head.get("base")
    if not isinstance(base_name, str):
        raise SpecError("[sweep] needs base = a morphology name or a design spec file", path=source)
    candidate = (root or Path(".")) / base_name
    base = load_design(candidate) if base_name.endswith(".toml") else design_for(base_name)
    params_cls = _params_class(base)
    specs = params_cls.specs()
    axes = []
    for name, raw in data.get("axes", {}).items():
        if name not in specs:
            raise SpecError(
                f"[axes] unknown parameter '{name}'{did_you_mean(name, specs)}",
                path=source,
                parameter=name,
            )
        axes.append(_axis(name, raw, specs[name].unit, specs[name].kind, source))
    if not axes:
        raise SpecError("[axes] names no parameter to sweep", path=source)
    metrics_table = data.get("metrics", {})
    names = metrics_table.get("names", ["chamber_volume_ml", "mass_g", "min_wall_mm"])
    options = {k: v for k, v in metrics_table.items() if k != "names"}
    samples = int(head.get("samples", 8))
    if samples < 1:
        raise SpecError(f"[sweep] samples = {samples}: must be at least 1", path=source)
    return SweepSpec(
        str(head.get("name", base.name)),
        base,
        tuple(axes),
        tuple(names),
        options,
        int(head.get("seed", 0)),
        samples,
        source,
        dict(plugins or {}),
    )


def _params_class(design: Design):
    from fabkit.actuators import get_morphology

    return get_morphology(design.morphology).params_class


def _axis(name: str, raw: Any, unit: str, kind: type, source: str | None) -> Axis:
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in _AXIS_KINDS:
        raise SpecError(
            f"[axes] {name}: expected one of {{values = [...]}}, "
            "{grid = [start, stop, count]} or {lhs = [low, high]}",
            path=source,
            parameter=name,
        )
    how, spec = next(iter(raw.items()))

    def q(v: Any) -> Any:
        return parse_quantity(v, unit, parameter=name) if isinstance(v, str) and unit else v

    if how == "values":
        if not isinstance(spec, list) or not spec:
            raise SpecError(f"[axes] {name}: values must be a non-empty list", path=source)
        return Axis(name, "values", tuple(q(v) for v in spec))
    if how == "grid":
        if not isinstance(spec, list) or len(spec) != 3 or int(spec[2]) < 1:
            raise SpecError(f"[axes] {name}: grid = [start, stop, count]", path=source)
        values = np.linspace(q(spec[0]), q(spec[1]), int(spec[2]))
        if kind is int:
            values = np.unique(np.round(values).astype(int))
        return Axis(name, "values", tuple(v.item() for v in values))
    if not isinstance(spec, list) or len(spec) != 2 or not q(spec[0]) < q(spec[1]):
        raise SpecError(f"[axes] {name}: lhs = [low, high] with low < high", path=source)
    if kind is int:
        raise SpecError(f"[axes] {name}: Latin hypercube axes must be real-valued", path=source)
    return Axis(name, "lhs", low=float(q(spec[0])), high=float(q(spec[1])))


def _short(values: dict[str, Any], axes: tuple[Axis, ...]) -> str:
    return ", ".join(
        f"{a.name}={values[a.name]:g}"
        if isinstance(values[a.name], float)
        else f"{a.name}={values[a.name]}"
        for a in axes
    )
