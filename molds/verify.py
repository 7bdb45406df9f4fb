"""Verification of a mold set: the seven checks of issue 3 and the two pour checks (access,
trapped air), run on every export.

1. ``closed-manifold``: every part is a closed, oriented manifold (also as an STL).
2. ``no-intrusion``: no part of the cast stage intrudes into the cast (< 0.1 % of its volume).
3. ``coverage``: >= 95 % of the cast surface outside declared open faces lies against a part.
4. ``cores-match-chambers``: cores (with the inserts inside the chambers, e.g. the lost-wax
   support rod) fill the designed chambers within 2 % of their volume.
5. ``no-overlap``: parts of one stage do not overlap in the assembled pose.
6. ``withdrawal``: each part leaves along its pull direction, in withdraw order, without
   colliding with the cast or the parts still in place (under 0.05 mm^3 swept through).
7. ``bed-fit``: each part fits the printer bed in its print orientation.
8. ``pour-access``: each connected region of each pour opens to the air at its top through at
   least a 1 mm opening past the parts in place during that pour (:mod:`fabkit.molds.openings`).
9. ``trapped-air``: filled from the bottom up while its air leaves through its top, no pour
   seals off a bubble of 1 mm^3 or more under a ceiling of its mold
   (:mod:`fabkit.molds.trapped_air`).

Draft on sliding faces is reported as structured warnings (the cast geometry is the design, so
its vertical walls cannot be tapered by the mold; the warning tells the user where demolding
relies on the silicone's flexibility and mold release).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fabkit.errors import GeometryError
from fabkit.solid import Solid, turn_to_z

from .base import CAST_STAGE, MoldPart, MoldSet, box_corners
from .openings import MIN_POUR_OPENING_MM, admits_opening, opens_to_air
from .trapped_air import MIN_POCKET_MM3, air_pockets, level_ceilings

#: Check limits (issue 3).
INTRUSION_LIMIT = 1e-3  # fraction of the cast volume
COVERAGE_LIMIT = 0.95  # fraction of the cast surface outside open faces
CORE_LIMIT = 0.02  # symmetric difference / chamber volume
OVERLAP_LIMIT = 1e-3  # fraction of the smaller part's volume
#: Withdrawal: a moving part may sweep through this much more of the cast and the parts in
#: place than it meets where it sits (mm^3; a 0.37 mm cube, a printer's resolution). The
#: largest kernel artefact found on faces that slide along each other, over 84 fuzzed mold
#: sets of every process at 32 and 48 segments, is 0.0087 mm^3 (a faceted corner of the
#: endplate tray). Absolute, not a share of the part: a mold half's 3 mm pin locked in a blind
#: hole sweeps 8.9 mm^3, 0.006 % of the half, and would tear the cast.
WITHDRAW_LIMIT_MM3 = 0.05
BED_LIMIT = 1.0  # largest extent / bed size

#: Coverage sampling: points on the cast surface (area-uniform, fixed seed), each probed this
#: far outside the surface (inside a part or not, by winding number). Not a clearance
#: further: the cast touches its molds and inserts (the clearance is between printed parts),
#: and a probe sent past it crosses thin inserts into cast again (the fish tail's 0.5 mm
#: film at 0.5 mm clearance).
COVERAGE_SAMPLES = 4000
COVERAGE_EPS_MM = 0.05
SAMPLE_SEED = 0

#: Withdrawal: the moving part is tested at these fractions of its extent along the pull
#: direction, plus at least every WITHDRAW_STEP_MM (thinner obstacles could be skipped).
WITHDRAW_STEP_MM = 2.0
WITHDRAW_MIN_STEPS = 4
WITHDRAW_FIRST_MM = (0.05, 0.5)

#: Relative volumes under this are kernel round-off (exactly touching solids), not contact.
NOISE = 1e-9
#: Absolute volumes (mm^3) under this are round-off of solids that touch face to face.
TOUCH_MM3 = 1e-6

CHECK_NAMES = (
    "closed-manifold",
    "no-intrusion",
    "coverage",
    "cores-match-chambers",
    "no-overlap",
    "withdrawal",
    "bed-fit",
    "pour-access",
    "trapped-air",
)


#: What to change when a check fails, by check name (the error's hint).
REMEDIES = {
    "bed-fit": "print on a larger printer: --set mold.bed_x=, mold.bed_y=, mold.bed_z= give its "
    "bed (default 250 x 210 x 210 mm), or make the design smaller",
    "withdrawal": "a part is locked in: an opening of the design that it does not declare as a "
    "Bore (a pin would form it), or an undercut along the part's pull direction",
    "closed-manifold": "a generated solid is broken: please report the design (fabkit --debug)",
    "trapped-air": "a pour would seal a bubble under a ceiling of its mold (a dome, a gap that "
    "opens downward), which the process laid out wrongly: please report the design "
    "(fabkit --debug)",
    "pour-access": "a poured region cannot be filled: one 'too narrow' is a chamber under "
    "1 mm wide where it faces up in its mold (thicken it); one 'covered' lies under a part of "
    "its mold, which the process laid out wrongly: please report the design (fabkit --debug)",
}


class MoldCheckError(GeometryError):
    """A mold set failed verification; ``report`` holds every check. The hint is the remedy
    of the first failing check that has one (:data:`REMEDIES`), else ``hint``; with
    ``overrides`` it is ``hint`` (the failures have a cause the remedies do not know, such as
    files edited after they were written)."""

    def __init__(
        self,
        message: str,
        report: VerificationReport,
        hint: str | None = None,
        *,
        overrides: bool = False,
    ) -> None:
        names = [c.name.split(":")[-1] for c in report.failures]
        remedy = next((REMEDIES[n] for n in names if n in REMEDIES), hint)
        super().__init__(message, hint=hint if overrides else remedy)
        self.report = report


@dataclass(frozen=True)
class CheckResult:
    """One check: ``value`` compared with ``limit`` (see each check for the sense)."""

    name: str
    passed: bool
    value: float
    limit: float
    part: str | None = None
    message: str = ""
    #: what a failing check found, one record each (the sealed regions, the trapped bubbles)
    details: tuple[dict[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        out = {
            "passed": self.passed,
            "value": self.value,
            "limit": self.limit,
            "part": self.part,
            "message": self.message,
        }
        if self.details:
            out["details"] = list(self.details)
        return out


@dataclass(frozen=True)
class VerificationReport:
    checks: tuple[CheckResult, ...]
    warnings: tuple[dict[str, Any], ...] = ()
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def check(self, name: str) -> CheckResult:
        return next(c for c in self.checks if c.name == name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "checks": {c.name: c.to_dict() for c in self.checks},
            "warnings": list(self.warnings),
            "timings_s": dict(self.timings_s),
        }

    def raise_for_failures(self, design: str = "mold set", hint: str | None = None) -> None:
        """Raise :class:`MoldCheckError` naming each failing check, part and amount (nothing
        is written by the callers that export)."""
        bad = self.failures
        if bad:
            text = "; ".join(f"{c.name} failed: {c.message}" for c in bad)
            raise MoldCheckError(f"{design}: {text}", self, hint)


# ---- geometry helpers -----------------------------------------------------------------------


def points_inside(solid: Solid, points: np.ndarray) -> np.ndarray:
    """Boolean mask of ``points`` inside ``solid``: its winding number about each point is
    not zero (exact for a closed, oriented manifold; a point on the surface may go either
    way, so callers probe off it)."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) == 0 or solid.is_empty:
        return np.zeros(len(pts), bool)
    return np.asarray(solid.manifold.winding_number(pts), int) != 0


def points_inside_any(solids: Iterable[Solid], points: np.ndarray) -> np.ndarray:
    """Boolean mask of ``points`` inside any of ``solids`` (the same as inside their union,
    without computing it): each solid is asked only about the points in its bounding box."""
    pts = np.asarray(points, float).reshape(-1, 3)
    inside = np.zeros(len(pts), bool)
    for solid in solids:
        if solid.is_empty:
            continue
        lo, hi = solid.bounds
        ask = ~inside & np.all((pts >= lo) & (pts <= hi), axis=1)
        if ask.any():
            inside[ask] = points_inside(solid, pts[ask])
    return inside


# ---- the checks -----------------------------------------------------------------------------


def check_closed(ms: MoldSet) -> CheckResult:
    worst, bad_part, msg = 0, None, "every part is a closed, oriented manifold"
    for p in ms.parts:
        try:
            p.solid.check(p.name)
            defects = 0
        except GeometryError as exc:
            defects = max(1, p.solid.stl_edge_defects()) if not p.solid.is_empty else 1
            if bad_part is None:
                bad_part, msg = p.name, str(exc)
        worst = max(worst, defects)
    return CheckResult("closed-manifold", bad_part is None, float(worst), 0.0, bad_part, msg)


def check_intrusion(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    cast_v = ms.cast.volume
    stage = ms.stage_parts(CAST_STAGE)
    # one boolean for all parts; attribute to single parts only when something intrudes.
    # The volumes' sum falls short of the union of the parts and the cast exactly by what
    # they share, the intrusion among it (a union is much cheaper than an intersection where
    # cores share the cast's cavity walls face for face)
    together = _stage_union(ms, parts, CAST_STAGE, with_cast=True).volume
    total = (sum(p.volume_mm3 for p in stage) + cast_v - together) / cast_v
    worst, who = total, None
    if total > NOISE:
        worst = 0.0
        for p in stage:
            frac = (parts[p.name] & ms.cast).volume / cast_v
            if frac > worst:
                worst, who = frac, p.name
    ok = worst < INTRUSION_LIMIT
    msg = (
        f"{who} intrudes {worst * cast_v:.3g} mm^3 ({100 * worst:.3g} % of the cast) into the "
        f"cast; limit {100 * INTRUSION_LIMIT:g} %"
        if who is not None
        else f"no part intrudes into the cast ({100 * worst:.2g} %)"
    )
    return CheckResult("no-intrusion", ok, worst, INTRUSION_LIMIT, who if not ok else None, msg)


def check_coverage(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    import trimesh

    mesh = ms.cast.to_trimesh()
    pts, faces = trimesh.sample.sample_surface(mesh, COVERAGE_SAMPLES, seed=SAMPLE_SEED)
    normals = mesh.face_normals[faces]
    keep = np.ones(len(pts), bool)
    for face in ms.open_faces:
        keep &= ~face.contains(pts)
    if not keep.any():
        return CheckResult("coverage", True, 1.0, COVERAGE_LIMIT, None, "all faces open")
    probe = pts[keep] + normals[keep] * COVERAGE_EPS_MM
    inside = points_inside_any((parts[p.name] for p in ms.stage_parts(CAST_STAGE)), probe)
    frac = float(inside.mean())
    ok = frac >= COVERAGE_LIMIT
    msg = f"{100 * frac:.2f} % of the cast surface (outside open faces) lies against a part"
    if not ok:
        miss = probe[~inside]
        msg += (
            f"; limit {100 * COVERAGE_LIMIT:g} %; uncovered points span "
            f"{np.round(miss.min(axis=0), 1).tolist()} to {np.round(miss.max(axis=0), 1).tolist()}"
        )
    return CheckResult("coverage", ok, frac, COVERAGE_LIMIT, None, msg)


def check_cores(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    # the cores hold the chambers and the spaces kept for parts put in after casting
    spaces = Solid.union_all(s for _, s in (*ms.chambers, *ms.core_spaces))
    if spaces.is_empty:
        return CheckResult("cores-match-chambers", True, 0.0, CORE_LIMIT, None, "no chambers")
    stage = ms.stage_parts(CAST_STAGE)
    cores = [p for p in stage if p.role == "core"]
    cores += [
        p
        for p in stage
        if p.role == "insert" and (parts[p.name] & spaces).volume > OVERLAP_LIMIT * p.volume_mm3
    ]
    # core material beyond the cast's bounds sits in the core seats and is not compared
    lo, hi = ms.cast.bounds
    filled = Solid.union_all(parts[p.name] for p in cores) & Solid.box_between(lo, hi)
    # vol(A ^ B) = 2 vol(A | B) - vol(A) - vol(B) (a union is cheap on coincident faces)
    diff = 2 * (filled + spaces).volume - filled.volume - spaces.volume
    frac = max(diff, 0.0) / spaces.volume
    ok = frac <= CORE_LIMIT
    names = ", ".join(p.name for p in cores) or "no core"
    held = " and the bores of " + ", ".join(n for n, _ in ms.core_spaces) if ms.core_spaces else ""
    msg = (
        f"{names}: {filled.volume:.1f} mm^3 in the design's envelope vs chambers{held} "
        f"{spaces.volume:.1f} mm^3; mismatch {100 * frac:.2f} % (limit {100 * CORE_LIMIT:g} %)"
    )
    return CheckResult(
        "cores-match-chambers", ok, frac, CORE_LIMIT, None if ok else (names or None), msg
    )


def check_overlap(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    worst, who, amount = 0.0, None, 0.0
    for stage in ms.stages:
        items = ms.stage_parts(stage)
        # the union's volume falls short of the sum exactly by the overlaps (the cast stage's
        # union with the cast, shared with the intrusion check, also by any intrusion)
        with_cast = stage == CAST_STAGE
        union = _stage_union(ms, parts, stage, with_cast=with_cast).volume
        total = sum(p.volume_mm3 for p in items) + (ms.cast.volume if with_cast else 0.0)
        if total - union <= NOISE * union:
            continue
        for i, a in enumerate(items):
            for b in items[i + 1 :]:
                sa, sb = parts[a.name], parts[b.name]
                if not _boxes_meet(sa, sb):
                    continue
                v = (sa & sb).volume
                frac = v / max(min(a.volume_mm3, b.volume_mm3), 1e-9)
                if frac > max(worst, NOISE):
                    worst, who, amount = frac, f"{a.name}+{b.name}", v
    ok = worst <= OVERLAP_LIMIT
    msg = (
        f"{who} overlap by {amount:.3g} mm^3 ({100 * worst:.3g} % of the smaller; limit "
        f"{100 * OVERLAP_LIMIT:g} %)"
        if who is not None
        else "no parts overlap"
    )
    return CheckResult("no-overlap", ok, worst, OVERLAP_LIMIT, None if ok else who, msg)


def check_withdrawal(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    worst, who, msg = 0.0, None, "every part leaves along its pull direction"
    for stage in ms.stages:
        items = ms.stage_parts(stage)
        in_place = {p.name for p in items}
        for p in sorted((q for q in items if q.withdraw_order > 0), key=lambda q: q.withdraw_order):
            if p.pull_direction is not None:
                hit, dist = _withdraw_collision(ms, stage, p, parts, in_place)
                if hit > worst:
                    worst, who = hit, p.name
                    msg = (
                        f"{p.name} collides after {dist:.2f} mm along "
                        f"{np.round(p.pull_direction, 3).tolist()}: {hit:.3g} mm^3 "
                        f"({100 * hit / p.volume_mm3:.3g} % of its volume; limit "
                        f"{WITHDRAW_LIMIT_MM3:g} mm^3)"
                    )
            in_place.discard(p.name)
    ok = worst <= WITHDRAW_LIMIT_MM3
    return CheckResult("withdrawal", ok, worst, WITHDRAW_LIMIT_MM3, None if ok else who, msg)


def _withdraw_collision(ms, stage, part: MoldPart, parts, in_place) -> tuple[float, float]:
    solid = parts[part.name]
    d = np.asarray(part.pull_direction, float)
    lo, hi = solid.bounds
    extent = float(np.ptp(box_corners(lo, hi) @ d))
    # an obstacle slips between two samples only if the step exceeds the part's chord along
    # the pull; the mean chord (volume / shadow area) sets the step, never under the minimum
    step = max(WITHDRAW_STEP_MM, 0.5 * part.volume_mm3 / max(_shadow_area(solid, d), 1e-9))
    n = max(WITHDRAW_MIN_STEPS, math.ceil(extent / step))
    dists = sorted({*WITHDRAW_FIRST_MM, *(extent * k / n for k in range(1, n + 1))})
    swept_lo = np.minimum(lo, lo + d * extent)
    swept_hi = np.maximum(hi, hi + d * extent)
    others = [parts[q] for q in sorted(in_place) if q != part.name]
    if stage == CAST_STAGE:
        others.append(ms.cast)
    swept = Solid.box_between(swept_lo - 1.0, swept_hi + 1.0)
    # obstacles one by one (a union of the cast with its cores costs more than the tests)
    obstacles = [o for o in others if _boxes_meet(o, swept)]

    hits: dict[int, dict[float, float]] = {}
    for t in dists:
        moved = solid.translate(d * t)
        for i, o in enumerate(obstacles):
            if _boxes_meet(moved, o):
                v = (moved & o).volume
                if v > 0.0:
                    hits.setdefault(i, {})[t] = v
    # What the part meets where it sits is the no-intrusion and no-overlap checks' (a part
    # rebuilt at another segment count than the design pokes out by microns along its whole
    # length): withdrawal counts, obstacle by obstacle, only what the move adds to it. The start
    # pose is measured only against obstacles the move meets by more than round-off (touching
    # faces are slow to cut, and what they leave is noise).
    start = {
        i: (solid & obstacles[i]).volume if max(by_t.values()) > TOUCH_MM3 else 0.0
        for i, by_t in hits.items()
    }
    worst, at = 0.0, 0.0
    for t in dists:
        v = sum(max(0.0, by_t.get(t, 0.0) - start[i]) for i, by_t in hits.items())
        if v > worst:
            worst, at = v, t
    return worst, at


def _shadow_area(solid: Solid, d: np.ndarray) -> float:
    """Area of the projection of ``solid`` on the plane normal to ``d``."""
    return float(solid.transform(turn_to_z(d)).manifold.project().area())


def check_bed(ms: MoldSet) -> CheckResult:
    bed = np.asarray(getattr(ms.features, "bed", (250.0, 210.0, 210.0)), float)
    worst, who, size = 0.0, None, (0.0, 0.0, 0.0)
    for p in ms.parts:
        if p.role not in ("mold", "core-mold", "support") or p.material != "pla":
            continue
        e = p.solid.extents
        # the part may be turned 90 deg about z on the bed
        ratio = min(max(e[0] / bed[0], e[1] / bed[1]), max(e[1] / bed[0], e[0] / bed[1]))
        ratio = max(ratio, e[2] / bed[2])
        if ratio > worst:
            worst, who, size = float(ratio), p.name, tuple(float(v) for v in e)
    ok = worst <= BED_LIMIT
    msg = (
        f"largest printed part {who} ({size[0]:.1f} x {size[1]:.1f} x {size[2]:.1f} mm as "
        f"printed) uses {100 * worst:.1f} % of the bed ({bed[0]:g} x {bed[1]:g} x "
        f"{bed[2]:g} mm; limit {100 * BED_LIMIT:g} %)"
    )
    return CheckResult("bed-fit", ok, worst, BED_LIMIT, None if ok else who, msg)


def check_pour_access(ms: MoldSet, parts: dict[str, Solid]) -> CheckResult:
    """Every connected region of every pour opens to the air at its top through an opening of
    at least ``MIN_POUR_OPENING_MM`` past the parts in place during that pour
    (:func:`fabkit.molds.openings.opens_to_air`): a region sealed under a part, or whose top
    is a point or a line, cannot be filled. A set read back from files has its pours (`pours/`)."""
    sealed, found, regions = [], [], 0
    for pour in ms.pours:
        up = pour.as_poured
        present = [
            parts[p.name].transform(up)
            for p in ms.stage_parts(pour.stage)
            if p.name not in pour.removed
        ]
        region = pour.solid.transform(up)
        roof = max([float(region.bounds[1][2])] + [float(s.bounds[1][2]) for s in present])
        for piece in region.components():
            if piece.volume <= 0:
                continue  # a void inside a region (an insert), not a region
            regions += 1
            if opens_to_air(piece, present, roof + 1.0):
                continue
            why = "covered" if admits_opening(piece) else "too narrow"
            top = float(piece.bounds[1][2])
            sealed.append(f"{pour.name} ({piece.volume:.1f} mm^3, top at z = {top:.2f} mm, {why})")
            found.append(
                {"pour": pour.name, "volume_mm3": piece.volume, "top_z_mm": top, "reason": why}
            )
    if not ms.pours:
        message = "no pours to check (a mold set written before its pours were)"
    elif sealed:
        message = (
            f"{len(sealed)} of {regions} poured regions have no {MIN_POUR_OPENING_MM:g} mm "
            f"opening to the air at their top: {', '.join(sealed[:4])}"
            + (" ..." if len(sealed) > 4 else "")
        )
    else:
        message = f"all {regions} poured regions open to the air at their tops"
    return CheckResult(
        "pour-access", not sealed, float(len(sealed)), 0.0, None, message, tuple(found)
    )


def check_trapped_air(ms: MoldSet) -> CheckResult:
    """No pour traps air: each region filled hydrostatically through its top
    (:func:`fabkit.molds.trapped_air.air_pockets`) leaves no bubble of ``MIN_POCKET_MM3`` or
    more. ``value`` is the largest bubble (mm^3); the bubbles' tops are in their pour's stage
    frame turned as poured (+z up; an upside-down pour's are turned over)."""
    found = [
        (pocket, pour.name)
        for pour in ms.pours
        for pocket in air_pockets(pour.solid.transform(pour.as_poured))
    ]
    worst = max(found, key=lambda f: f[0].volume_mm3, default=None)
    if not ms.pours:
        message = "no pours to check (a mold set written before its pours were)"
    elif worst is None:
        message = f"no pour traps a bubble of {MIN_POCKET_MM3:g} mm^3 or more"
    else:
        pocket, name = worst
        x, y, z = pocket.top_mm
        message = (
            f"{len(found)} trapped bubble(s); the largest, {pocket.volume_mm3:.1f} mm^3 in {name}, "
            f"{pocket.height_mm:.1f} mm tall under a ceiling at ({x:.1f}, {y:.1f}, {z:.1f}) mm"
        )
    value = 0.0 if worst is None else worst[0].volume_mm3
    details = tuple(
        {
            "pour": name,
            "volume_mm3": pocket.volume_mm3,
            "top_mm": list(pocket.top_mm),
            "height_mm": pocket.height_mm,
        }
        for pocket, name in found
    )
    return CheckResult(
        "trapped-air",
        worst is None,
        value,
        MIN_POCKET_MM3,
        None,  # a pour, not a part: named in the message and the details
        message,
        details,
    )


def draft_warnings(ms: MoldSet, parts: dict[str, Solid]) -> list[dict[str, Any]]:
    """Per withdrawn mold part: the area of faces sliding on the cast with less than the
    wanted draft (``features.draft_angle``)."""
    angle = float(getattr(ms.features, "draft_angle", 1.0))
    if angle <= 0:
        return []
    out = []
    for p in ms.stage_parts(CAST_STAGE):
        if p.role != "mold" or p.pull_direction is None:
            continue
        mesh = parts[p.name].to_trimesh()
        n = mesh.face_normals
        sliding = np.abs(n @ np.asarray(p.pull_direction)) < math.sin(math.radians(angle))
        if not sliding.any():
            continue
        centres = mesh.triangles_center[sliding] + n[sliding] * COVERAGE_EPS_MM
        touching = points_inside(ms.cast, centres)
        area = float(mesh.area_faces[sliding][touching].sum())
        if area > 0:
            out.append(
                {
                    "code": "draft",
                    "part": p.name,
                    "area_mm2": area,
                    "message": f"{p.name}: {area:.0f} mm^2 of cavity wall slides on the cast "
                    f"with under {angle:g} deg draft (the design's walls are vertical); "
                    "use mold release",
                }
            )
    return out


def ceiling_warnings(ms: MoldSet, parts: dict[str, Solid]) -> list[dict[str, Any]]:
    """Per rubber pour: the level ceilings over its liquid
    (:func:`fabkit.molds.trapped_air.level_ceilings`), named by the part above the largest
    (a sheet's, a wax core's or the mold's underside). A report: the voxel check cannot see a
    film of air under a flat face joined sideways to the top."""
    from fabkit.materials import get_material

    out = []
    for pour in ms.pours:
        if get_material(pour.material).mix_ratio_by_mass is None:
            continue  # wax is injected and topped up, not poured and degassed
        found = level_ceilings(pour.solid.transform(pour.as_poured))
        if not found:
            continue
        big = found[0]
        # back into the stage's frame (as_poured is a half turn or nothing: its own inverse)
        probe = (pour.as_poured[:3, :3] @ np.asarray(big.probe_mm))[None, :]
        above = next(
            (
                p.name
                for p in ms.stage_parts(pour.stage)
                if p.name not in pour.removed and points_inside(parts[p.name], probe)[0]
            ),
            "cured rubber" if points_inside(ms.cast, probe)[0] else "mold",
        )
        total = sum(c.area_mm2 for c in found)
        out.append(
            {
                "code": "ceiling",
                "part": above,
                "area_mm2": total,
                "message": f"{pour.name}: {len(found)} level ceiling(s) over the rising rubber "
                f"({total:.0f} mm^2; the largest, {big.area_mm2:.0f} mm^2, under the {above}): "
                "air can stay under them; pour slowly from one side and degas the filled mold "
                "again",
            }
        )
    return out


def _stage_union(
    ms: MoldSet, parts: dict[str, Solid], stage: str, with_cast: bool = False
) -> Solid:
    """Union of a stage's assembled parts (and the cast, ``with_cast``), computed once per
    verification (cached in ``parts`` under a key no part name can take)."""
    key = f"\0union:{stage}:{with_cast}"
    if key not in parts:
        solids = [parts[p.name] for p in ms.stage_parts(stage)]
        parts[key] = Solid.union_all([*solids, ms.cast] if with_cast else solids)
    return parts[key]


def _boxes_meet(a: Solid, b: Solid) -> bool:
    la, ha = a.bounds
    lb, hb = b.bounds
    return bool(np.all(la <= hb) and np.all(lb <= ha))


def verify(ms: MoldSet) -> VerificationReport:
    """Run the nine checks (and the draft report) on ``ms``."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    parts = ms.assembled_parts()
    timings["place"] = time.perf_counter() - t0
    results = []
    runs = [
        ("closed-manifold", lambda: check_closed(ms)),
        ("no-intrusion", lambda: check_intrusion(ms, parts)),
        ("coverage", lambda: check_coverage(ms, parts)),
        ("cores-match-chambers", lambda: check_cores(ms, parts)),
        ("no-overlap", lambda: check_overlap(ms, parts)),
        ("withdrawal", lambda: check_withdrawal(ms, parts)),
        ("bed-fit", lambda: check_bed(ms)),
        ("pour-access", lambda: check_pour_access(ms, parts)),
        ("trapped-air", lambda: check_trapped_air(ms)),
    ]
    for name, run in runs:
        t = time.perf_counter()
        results.append(run())
        timings[name] = time.perf_counter() - t
    t = time.perf_counter()
    warnings = draft_warnings(ms, parts) + ceiling_warnings(ms, parts)
    timings["draft"] = time.perf_counter() - t
    return VerificationReport(tuple(results), tuple(warnings), timings)
