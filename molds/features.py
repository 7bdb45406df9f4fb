"""Mold features shared by every casting process: parameters and the solids they make.

All lengths are millimetres. The features are the ones every printed mold of thesis 3.3 needs:
walls, printer clearance, conical alignment keys on the split plane (Fig. 3-11 C: "combine
bottom mold, top mold and wax core using pins"), draft on sliding faces, clamp ears with screw
holes ("alignment pins and screws", Process 3.3 step 5), the split plane and the printer bed.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import manifold3d as m3d
import numpy as np

from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid, turn_to_z

#: Features added to a part reach this far into it so the union fuses them (touching faces
#: alone may leave separate shells).
EMBED_MM = 0.5


@dataclass(frozen=True)
class MoldFeatures(Params):
    """Mold feature parameters with defaults for FDM-printed PLA molds."""

    prefix = "mold"

    wall: float = param(3.0, "mm", lo=0.8, hi=50.0, doc="mold wall thickness")
    #: lo: below any printer's resolution (~0.1 mm); nearer 0 mating parts share faces, which
    #: leave non-manifold edges and faceted keys that collide (found at 0 and 0.005 mm)
    clearance: float = param(
        0.2, "mm", lo=0.05, hi=2.0, doc="printer clearance between mating printed parts"
    )
    key_count: int = param(4, lo=0, hi=32, kind=int, doc="conical alignment keys per split")
    key_diameter: float = param(6.0, "mm", lo=1.0, hi=50.0, doc="alignment key base diameter")
    key_height: float = param(4.0, "mm", lo=0.5, hi=50.0, doc="alignment key height")
    key_tip_ratio: float = param(
        0.5, lo=0.1, hi=1.0, doc="key tip diameter / base diameter (cone taper)"
    )
    draft_angle: float = param(1.0, "deg", lo=0.0, hi=15.0, doc="draft wanted on sliding faces")
    seat_depth: float = param(
        5.0, "mm", lo=0.5, hi=100.0, doc="how far core seats hold a rod beyond the cast"
    )
    core_mold_wall: float = param(
        5.0, "mm", lo=1.0, hi=50.0, doc="silicone thickness around a lost-wax core model"
    )
    ear_length: float = param(10.0, "mm", lo=0.0, hi=100.0, doc="clamp ear reach (0: none)")
    ear_thickness: float = param(4.0, "mm", lo=1.0, hi=50.0, doc="clamp ear thickness per half")
    screw_diameter: float = param(3.4, "mm", lo=1.0, hi=20.0, doc="clamp screw hole (M3)")
    split_offset: float = param(
        0.0,
        "mm",
        lo=-100.0,
        hi=100.0,
        doc="lost-wax split plane above the cast's mid-height (refused where the halves must "
        "split through the support rods' axis or a clamped sheet)",
    )
    bed_x: float = param(250.0, "mm", lo=10.0, hi=2000.0, doc="printer bed x")
    bed_y: float = param(210.0, "mm", lo=10.0, hi=2000.0, doc="printer bed y")
    bed_z: float = param(210.0, "mm", lo=10.0, hi=2000.0, doc="printer build height")
    min_print_width: float = param(
        0.8,
        "mm",
        lo=0.0,
        hi=5.0,
        doc="narrowest wall the printer makes (two perimeters of a 0.4 mm nozzle); narrower "
        "ridges of printed parts are reported (0: not looked for)",
    )

    @property
    def bed(self) -> tuple[float, float, float]:
        return (self.bed_x, self.bed_y, self.bed_z)

    @property
    def flange(self) -> float:
        """Margin around a cavity on a split plane: wall, key, wall (keys stay clear)."""
        return 2.0 * self.wall + (self.key_diameter + 2 * self.clearance if self.key_count else 0)

    def rules(self) -> Iterator[ValidationError]:
        if self.screw_diameter >= self.ear_thickness * 4 and self.ear_length > 0:
            yield self.fail(
                "screw_diameter",
                f"must be under 4 x ear_thickness = {4 * self.ear_thickness:g} mm for the clamp "
                "ears",
            )
        if self.ear_length > 0 and self.ear_length < self.screw_diameter + 2 * 0.8:
            yield self.fail(
                "ear_length",
                f"must leave 0.8 mm around the {self.screw_diameter:g} mm screw hole",
            )


# ---- split plane --------------------------------------------------------------------------


def split_at(solid: Solid, z: float) -> tuple[Solid, Solid]:
    """The parts of ``solid`` below and above the plane ``z`` (the split plane)."""
    below = Solid(solid.manifold.trim_by_plane((0.0, 0.0, -1.0), -float(z)))
    above = Solid(solid.manifold.trim_by_plane((0.0, 0.0, 1.0), float(z)))
    return below, above


def footprint(solids: Iterable[Solid]) -> m3d.CrossSection:
    """Union of the xy projections of ``solids`` (for keeping features clear of a cavity)."""
    out = m3d.CrossSection()
    for s in solids:
        if not s.is_empty:
            out = out + s.manifold.project()
    return out


# ---- alignment keys -------------------------------------------------------------------------


def key_positions(
    forbidden: m3d.CrossSection,
    lo: Sequence[float],
    hi: Sequence[float],
    f: MoldFeatures,
) -> list[tuple[float, float]]:
    """Up to ``f.key_count`` key centres in the rectangle ``lo``..``hi`` (xy of the split face)
    whose key bases stay at least ``f.wall`` clear of ``forbidden`` (the cavity's projection)
    and of the rectangle's edges. Candidates are the corners first, then edge midpoints, then
    points along the edges; the keys chosen are spread out (farthest-point order)."""
    if f.key_count == 0:
        return []
    r = f.key_diameter / 2 + f.clearance
    inset = f.wall + r
    x0, y0 = lo[0] + inset, lo[1] + inset
    x1, y1 = hi[0] - inset, hi[1] - inset
    if x1 < x0 or y1 < y0:
        return []
    ts = np.linspace(0.0, 1.0, 9)
    cands = [(x0, y0), (x1, y1), (x1, y0), (x0, y1)]
    cands += [(x0 + t * (x1 - x0), y) for t in ts for y in (y0, y1)]
    cands += [(x, y0 + t * (y1 - y0)) for t in ts for x in (x0, x1)]
    keep_out = (
        forbidden.offset(f.wall + r, m3d.JoinType.Round) if not forbidden.is_empty() else None
    )
    ok: list[tuple[float, float]] = []
    for c in cands:
        if keep_out is not None:
            probe = m3d.CrossSection.circle(1e-3, 8).translate(c)
            if (probe ^ keep_out).area() > 0.0:
                continue
        if all(np.hypot(c[0] - o[0], c[1] - o[1]) > 1e-6 for o in ok):
            ok.append(c)
    if not ok:
        return []
    chosen = [ok[0]]
    while len(chosen) < min(f.key_count, len(ok)):
        dist = [min(np.hypot(c[0] - o[0], c[1] - o[1]) for o in chosen) for c in ok]
        chosen.append(ok[int(np.argmax(dist))])
    return chosen


def key_solids(
    positions: Sequence[tuple[float, float]],
    z: float,
    f: MoldFeatures,
    segments: int = 32,
    *,
    down: bool = False,
) -> tuple[Solid, Solid]:
    """Conical keys standing on the plane ``z`` (added to the lower part) and their sockets
    (the keys grown by the clearance, cut from the upper part). ``down``: the mirror image,
    keys hanging from the upper part into sockets in the lower one (for a thin upper part)."""
    r0, h = f.key_diameter / 2, f.key_height
    r1 = r0 * f.key_tip_ratio
    c = f.clearance
    keys, sockets = [], []
    for x, y in positions:
        # the base reaches EMBED_MM into the key's own part so the key fuses with it
        if down:
            key = Solid.cylinder(
                r1, h + EMBED_MM, base=(x, y, z - h), radius_top=r0, segments=segments
            )
            socket = Solid.cylinder(
                r1 + c, h + c, base=(x, y, z - h - c + 1e-3), radius_top=r0 + c, segments=segments
            )
        else:
            key = Solid.cylinder(
                r0, h + EMBED_MM, base=(x, y, z - EMBED_MM), radius_top=r1, segments=segments
            )
            socket = Solid.cylinder(
                r0 + c, h + c, base=(x, y, z - 1e-3), radius_top=r1 + c, segments=segments
            )
        keys.append(key)
        sockets.append(socket)
    return Solid.union_all(keys), Solid.union_all(sockets)


# ---- clamp ears -----------------------------------------------------------------------------


def closing_words(f: MoldFeatures) -> str:
    """How two mold halves are closed with these features: on their keys (if any), held by
    screws through the clamp ears (if any), else by clamps."""
    keys = "on the alignment keys " if f.key_count else ""
    hold = "clamp the ears with screws" if f.ear_length > 0 else "hold them shut with clamps"
    return f"{keys}and {hold}"


def clamp_ears(
    lo: Sequence[float], hi: Sequence[float], z: float, f: MoldFeatures, segments: int = 24
) -> tuple[Solid, Solid]:
    """Clamp ears on the +-y sides of the block ``lo``..``hi`` at the split plane ``z``: one
    ear per side near each x end, ``f.ear_thickness`` below (lower part) and above (upper
    part), each with a screw hole through both. Returns ``(lower ears, upper ears)``."""
    if f.ear_length <= 0:
        return Solid.empty(), Solid.empty()
    t, e = f.ear_thickness, f.ear_length
    # as wide as two thirds of their reach, but within the block's length less a wall at each
    # end: a wider ear at one end reached past the other end's wall, into the rim a bottom
    # piece stands there (retractable pin: 27-285 mm^3 at ear_length 80-100 mm)
    w = min(max(f.screw_diameter + 4 * 0.8, 2 * e / 3), hi[0] - lo[0] - 2 * f.wall)
    lower, upper, holes = [], [], []
    for xc in (lo[0] + w / 2 + f.wall, hi[0] - w / 2 - f.wall):
        for sign, y_face in ((-1.0, lo[1]), (1.0, hi[1])):
            y_out, y_in = y_face + sign * e, y_face - sign * EMBED_MM
            ylo, yhi = min(y_in, y_out), max(y_in, y_out)
            lower.append(Solid.box_between((xc - w / 2, ylo, z - t), (xc + w / 2, yhi, z)))
            upper.append(Solid.box_between((xc - w / 2, ylo, z), (xc + w / 2, yhi, z + t)))
            yh = y_face + sign * e / 2
            holes.append(
                Solid.cylinder(
                    f.screw_diameter / 2, 2 * t + 2, base=(xc, yh, z - t - 1), segments=segments
                )
            )
    return (
        Solid.union_all(lower).cut_all(holes),
        Solid.union_all(upper).cut_all(holes),
    )


def axis_cylinder(
    radius: float,
    start: Sequence[float],
    direction: Sequence[float],
    length: float,
    segments: int = DEFAULT_SEGMENTS,
) -> Solid:
    """A cylinder from ``start`` along the unit ``direction`` (axis-aligned directions use the
    kernel's own axis construction, so vertices match other solids built the same way)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    start = np.asarray(start, float)
    for k, name in enumerate("xyz"):
        if abs(abs(d[k]) - 1.0) < 1e-9:
            base = start if d[k] > 0 else start + d * length
            return Solid.cylinder(radius, length, axis=name, base=base, segments=segments)
    mat = turn_to_z(d).T  # +z to d
    mat[:3, 3] = start
    return Solid.cylinder(radius, length, segments=segments).transform(mat)
