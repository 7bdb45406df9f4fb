"""Printed parts' ridges too narrow to print: regions narrower than the printer's narrowest
wall (``features.min_print_width``, two perimeters of a 0.4 mm nozzle by default) that stand
up through several layers of the part as printed.

Each part is sliced in its print pose every :data:`LAYER_MM`; an opening of each section
(inset, then outset, by half the width; mitred corners, so a right-angled corner loses
nothing) leaves out what is narrower than the width. A piece of :data:`MIN_AREA_MM2` or more
left out in :data:`RIDGE_LAYERS` consecutive layers is a ridge: a slicer drops it or lays a
single line, and the cast comes out other than designed. A horizontal rod lying on the bed
is narrow in its first and last layer only, and prints as lines there. A report, not a check:
what a printer makes depends on the printer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import manifold3d as m3d
import numpy as np

from fabkit.solid import Solid

from .base import PRINT_MATERIAL, MoldSet
from .features import MoldFeatures

__all__ = [
    "LAYER_MM",
    "MIN_AREA_MM2",
    "RIDGE_LAYERS",
    "NarrowRidge",
    "narrow_layers",
    "narrow_ridges",
    "printability_warnings",
]

#: Slices this far apart (mm), a coarse printer's layers.
LAYER_MM = 0.25
#: Consecutive narrow layers that make a ridge (0.75 mm of height).
RIDGE_LAYERS = 3
#: The least area (mm^2) of a narrow piece of one section: a 0.4 mm wide ridge 1 mm long.
MIN_AREA_MM2 = 0.4
#: Each section is first simplified to within this (mm): a faceted arc's hundreds of vertices
#: cost the offsets 4x their time, and 0.02 mm is far under any width looked for.
SIMPLIFY_MM = 0.02


@dataclass(frozen=True)
class NarrowRidge:
    """Narrow layers ``z_mm`` (lowest, highest) of a part as printed, the largest narrow
    piece's area, the box (print frame, mm) around every narrow piece of the run's layers, and
    the most narrow pieces one layer has (a row of fins is one ridge of many pieces)."""

    z_mm: tuple[float, float]
    area_mm2: float
    box_mm: tuple[float, float, float, float]
    pieces: int = 1


def narrow_layers(solid: Solid, width: float) -> list[tuple[float, float, tuple, int]]:
    """``(z, largest narrow area, box (x0, y0, x1, y1) of the narrow pieces, their count)`` of
    each layer of ``solid`` whose section has pieces narrower than ``width`` of
    :data:`MIN_AREA_MM2` or more (only those pieces count)."""
    r = width / 2
    lo, hi = solid.bounds
    out = []
    for z in np.arange(lo[2] + LAYER_MM / 2, hi[2], LAYER_MM):
        section = solid.manifold.slice(float(z)).simplify(SIMPLIFY_MM)
        opened = section.offset(-r, m3d.JoinType.Miter).offset(r, m3d.JoinType.Miter)
        left_out = section - opened
        if left_out.area() < MIN_AREA_MM2:
            continue
        pieces = [(q.area(), q.bounds()) for q in left_out.decompose()]
        pieces = [(a, b) for a, b in pieces if a >= MIN_AREA_MM2]
        if pieces:
            box = np.array([b for _, b in pieces], float)
            around = (*box[:, :2].min(axis=0), *box[:, 2:].max(axis=0))
            area = max(a for a, _ in pieces)
            out.append((float(z), float(area), tuple(float(v) for v in around), len(pieces)))
    return out


def narrow_ridges(solid: Solid, width: float) -> list[NarrowRidge]:
    """Runs of :data:`RIDGE_LAYERS` or more consecutive narrow layers of ``solid``."""
    layers = narrow_layers(solid, width)
    ridges, start = [], 0
    for i in range(1, len(layers) + 1):
        if i == len(layers) or layers[i][0] - layers[i - 1][0] > 1.5 * LAYER_MM:
            run = layers[start:i]
            if len(run) >= RIDGE_LAYERS:
                boxes = np.array([layer[2] for layer in run])
                around = (*boxes[:, :2].min(axis=0), *boxes[:, 2:].max(axis=0))
                ridges.append(
                    NarrowRidge(
                        (run[0][0], run[-1][0]),
                        max(layer[1] for layer in run),
                        tuple(float(v) for v in around),
                        max(layer[3] for layer in run),
                    )
                )
            start = i
    return ridges


def printability_warnings(ms: MoldSet, width: float | None = None) -> list[dict[str, Any]]:
    """One ``narrow`` warning per printed part with ridges narrower than ``width`` (default:
    the set's ``features.min_print_width``; 0 looks at nothing)."""
    if width is None:  # a set read back from files has no MoldFeatures: the default then
        width = getattr(ms.features, "min_print_width", MoldFeatures().min_print_width)
    w = float(width)
    if w <= 0:
        return []
    out = []
    for p in ms.parts:
        if p.material != PRINT_MATERIAL:
            continue
        ridges = narrow_ridges(p.solid, w)
        if not ridges:
            continue
        tall = max(ridges, key=lambda q: q.z_mm[1] - q.z_mm[0])
        x0, y0, x1, y1 = tall.box_mm
        out.append(
            {
                "code": "narrow",
                "part": p.name,
                "width_mm": w,
                "ridges": [
                    {
                        "z_mm": list(q.z_mm),
                        "area_mm2": q.area_mm2,
                        "box_mm": list(q.box_mm),
                        "pieces": q.pieces,
                    }
                    for q in ridges
                ],
                "message": f"{p.name}: {len(ridges)} ridge(s) narrower than {w:g} mm, the "
                f"tallest from z = {tall.z_mm[0]:.2f} to {tall.z_mm[1]:.2f} mm as printed, "
                f"{_pieces(tall.pieces)}in x {x0:.1f}-{x1:.1f}, y {y0:.1f}-{y1:.1f} mm; a "
                "printer that makes "
                f"nothing narrower prints it thinner or not at all (mold.min_print_width "
                "sets the width)",
            }
        )
    return out


def _pieces(n: int) -> str:
    return "" if n == 1 else f"{n} pieces side by side "
