"""The printed parts of the default mold sets have no knife ridges: no region narrower than
two perimeters of a 0.4 mm nozzle stands up through several layers (a slicer drops it or
prints it as one line, and the cast comes out other than designed)."""

from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest

from fabkit.actuators import get_morphology
from fabkit.molds import REGISTRY, processes_for
from fabkit.molds.lost_wax_steps import PRINT_MATERIAL
from fabkit.solid import Solid

#: Two perimeters of a 0.4 mm nozzle.
MIN_WIDTH_MM = 0.8
#: Slices this far apart, as a coarse printer's layers.
LAYER_MM = 0.25
#: A narrow region is a ridge when it stands through this many consecutive layers (0.75 mm)
#: and is at least this long: a horizontal rod's first and last layers are narrow strips, one
#: layer each, and print as lines; the rounding an opening takes off a corner is ~0.2 r^2.
RIDGE_LAYERS = 3
RIDGE_AREA_MM2 = MIN_WIDTH_MM / 2 * 1.0


def narrow_layers(solid: Solid, width: float = MIN_WIDTH_MM) -> list[tuple[float, float]]:
    """``(z, area)`` of each layer whose section has regions narrower than ``width``: what
    an opening (inset then outset by width / 2) of the section takes away, in pieces of
    :data:`RIDGE_AREA_MM2` or more."""
    r = width / 2
    lo, hi = solid.bounds
    out = []
    for z in np.arange(lo[2] + LAYER_MM / 2, hi[2], LAYER_MM):
        section = solid.manifold.slice(float(z))
        opened = section.offset(-r, m3d.JoinType.Round).offset(r, m3d.JoinType.Round)
        pieces = [q.area() for q in (section - opened).decompose()]
        area = sum(a for a in pieces if a >= RIDGE_AREA_MM2)
        if area > 0:
            out.append((float(z), area))
    return out


def ridges(solid: Solid) -> list[tuple[float, float]]:
    """The ``(lowest z, highest z)`` of each run of RIDGE_LAYERS or more narrow layers."""
    zs = [z for z, _ in narrow_layers(solid)]
    runs, start = [], 0
    for i in range(1, len(zs) + 1):
        if i == len(zs) or zs[i] - zs[i - 1] > 1.5 * LAYER_MM:
            if i - start >= RIDGE_LAYERS:
                runs.append((zs[start], zs[i - 1]))
            start = i
    return runs


def _printed(morphology, process):
    m = get_morphology(morphology)
    ms = REGISTRY[process].make(m.build(m.params_class()))
    return [p for p in ms.parts if p.material == PRINT_MATERIAL]


CASES = [
    (m, p)
    for m in ("ribbed", "cylindrical", "pleated", "finger", "fish_tail")
    for p in processes_for(m)
    if REGISTRY[p].available and not (m == "ribbed" and p == "lost-wax")
]


@pytest.mark.parametrize(("morphology", "process"), CASES)
def test_printed_parts_have_no_knife_ridges(morphology, process):
    found = {p.name: ridges(p.solid) for p in _printed(morphology, process)}
    assert not any(found.values()), {k: v for k, v in found.items() if v}


def test_a_ridge_is_found_and_a_rod_on_the_bed_is_not():
    """A 0.5 mm fin 2 mm tall on a plate is a ridge; a 1.6 mm wide one is not; a rod lying on
    the bed (a 1.2 mm one: narrow only in its first and last layers) is not."""
    plate = Solid.box_between((0, 0, 0), (20, 20, 2))
    thin = plate + Solid.box_between((5, 2, 2), (5.5, 18, 4))
    thick = plate + Solid.box_between((5, 2, 2), (6.6, 18, 4))
    rod = Solid.cylinder(0.6, 30.0, axis="x", base=(0, 0, 0.6), segments=48)
    (run,) = ridges(thin)
    assert 2.0 < run[0] < run[1] < 4.0
    assert ridges(thick) == [] and ridges(rod) == []
    assert len(narrow_layers(rod)) == 2  # where it meets the bed, and at its top
