"""Assembled and exploded previews of a mold set, drawn for its build sheet (thesis 3.3).

This module's one job is the geometry and pictures of how a :class:`~fabkit.molds.base.MoldSet`
goes together: the stages in build order, the exploded pose (each withdrawn part moved along its
pull direction by a step times its rank among the parts leaving the same way) and the two PNGs
written next to ``BUILD.md``, parts coloured by role. It knows nothing of pours or masses; the
numbers and the Markdown are in :mod:`fabkit.molds.buildsheet`, which re-exports these names.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from fabkit.solid import Solid

from .base import CAST_STAGE, MoldPart, MoldSet

__all__ = [
    "ASSEMBLED_PNG",
    "CAST_COLOR",
    "EXPLODED_PNG",
    "EXPLODE_FRACTION",
    "MOLD_ALPHA",
    "ROLE_COLORS",
    "SOLID_ALPHA",
    "explode_distance",
    "exploded_parts",
    "preview_pngs",
    "stages_in_order",
]

#: Preview colours by role (matplotlib names), and of the designed cast.
ROLE_COLORS: Mapping[str, str] = {
    "mold": "tab:blue",
    "core": "gold",
    "core-mold": "tab:purple",
    "insert": "dimgray",
    "film": "tab:green",
    "support": "tab:orange",
}
CAST_COLOR = "tab:red"
MOLD_ALPHA = 0.35  # printed and rubber molds see-through, so the cast and cores show
SOLID_ALPHA = 0.9

#: Exploded view: a part moves along its pull direction by EXPLODE_FRACTION of its stage's
#: largest extent, times its rank among the parts leaving the same way (first out is farthest).
EXPLODE_FRACTION = 0.6

#: File names of the previews written next to BUILD.md.
ASSEMBLED_PNG = "build-assembled.png"
EXPLODED_PNG = "build-exploded.png"


def stages_in_order(ms: MoldSet) -> tuple[str, ...]:
    """Stages in build order: auxiliary assemblies first, the cast stage last."""
    rest = [s for s in ms.stages if s != CAST_STAGE]
    return (*rest, CAST_STAGE) if CAST_STAGE in ms.stages else tuple(rest)


def explode_distance(ms: MoldSet, stage: str) -> float:
    """Step (mm) by which the exploded view moves a part of ``stage`` along its pull direction:
    :data:`EXPLODE_FRACTION` of the stage's largest extent (rounded to whole mm)."""
    solids = [p.assembled for p in ms.stage_parts(stage)]
    if stage == CAST_STAGE:
        solids.append(ms.cast)
    bounds = np.array([b.bounds for b in solids if not b.is_empty])  # (n, 2, 3)
    lo, hi = bounds[:, 0].min(axis=0), bounds[:, 1].max(axis=0)
    return float(max(1.0, round(EXPLODE_FRACTION * float(np.max(hi - lo)))))


def exploded_parts(
    ms: MoldSet, stage: str, step_mm: float | None = None
) -> list[tuple[MoldPart, Solid]]:
    """``(part, solid)`` of ``stage`` in the exploded pose: each part with a pull direction
    moved along it by ``step_mm`` (default :func:`explode_distance`) times its rank among the
    parts leaving the same way, the first to leave farthest; the others stay in place."""
    if step_mm is None:
        step_mm = explode_distance(ms, stage)
    parts = ms.stage_parts(stage)
    out = []
    for p in parts:
        if p.pull_direction is None:
            out.append((p, p.assembled))
            continue
        same = sorted(
            (q for q in parts if q.pull_direction == p.pull_direction),
            key=lambda q: (q.withdraw_order, q.name),
        )
        rank = len(same) - same.index(p)  # the first to leave moves farthest
        shift = np.asarray(p.pull_direction) * step_mm * rank
        out.append((p, p.assembled.translate(tuple(float(v) for v in shift))))
    return out


def preview_pngs(ms: MoldSet) -> dict[str, bytes]:
    """``{ASSEMBLED_PNG: ..., EXPLODED_PNG: ...}``: one panel per stage, parts coloured by role
    (:data:`ROLE_COLORS`), the designed cast in :data:`CAST_COLOR`."""
    from fabkit.preview import Layer, render_png

    def layers(stage: str, placed) -> list:
        out = []
        for p, solid in placed:
            alpha = MOLD_ALPHA if p.role in ("mold", "core-mold") else SOLID_ALPHA
            out.append(Layer(solid, ROLE_COLORS[p.role], alpha, p.name))
        if stage == CAST_STAGE:
            out.append(Layer(ms.cast, CAST_COLOR, SOLID_ALPHA, "cast"))
        return out

    assembled, exploded = [], []
    for stage in stages_in_order(ms):
        parts = ms.stage_parts(stage)
        assembled.append((f"{stage}: assembled", layers(stage, [(p, p.assembled) for p in parts])))
        d = explode_distance(ms, stage)
        exploded.append(
            (f"{stage}: exploded ({d:g} mm steps)", layers(stage, exploded_parts(ms, stage, d)))
        )
    return {ASSEMBLED_PNG: render_png(assembled), EXPLODED_PNG: render_png(exploded)}
