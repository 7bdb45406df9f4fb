"""Air trapped by a pour: the pockets of a poured region that the rising liquid seals off.

A pour fills its region from the bottom up (the liquid runs down first) while the air leaves
through the region's top, the free surface at the fill line. Hydrostatic filling: when the
level reaches height ``h``, the air is the part of the region above ``h``, and a point ``v``
of the region keeps its air exactly when, at the level of ``v`` itself, ``v`` is still joined
through the region above that level to the top. A point whose every path to the top dips below
it (a dome of the mold's ceiling, a pleat's gap opening downward) holds a bubble: trapped air.

On a voxel grid of pitch ``h`` with layers ``k``: voxel ``v`` in layer ``k(v)`` is trapped when
it is not in a component of ``{u : k(u) >= k(v)}`` (26-connected: air may step diagonally)
that reaches the top layer. A voxel whose column runs up to the top inside the region is open;
only the others (under a ceiling) are swept, from the top down, one labelling of each layer
with the layer above it, merged into the components above (union-find over the few layer
components), so one sweep classifies every voxel. Flat ceilings joined sideways to the top
trap nothing here; the layer test ignores the sub-voxel slope of a ceiling, so pockets
shallower than a layer are not seen. :func:`level_ceilings` finds those flat ceilings on the
region's surface instead (a report, not a check: a slow pour from one side and a second degas
clear most of them). The region's top layer is taken as open everywhere (whether a part
covers it is the pour-access check's question).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fabkit.errors import ValidationError
from fabkit.solid import Solid

__all__ = [
    "LEVEL_CEILING_DEG",
    "MIN_CEILING_MM2",
    "MIN_POCKET_MM3",
    "VOXEL_MM",
    "AirPocket",
    "LevelCeiling",
    "air_pockets",
    "level_ceilings",
    "rasterize",
]

#: Voxel pitch of the analysis (mm): half the narrowest pour opening
#: (:data:`fabkit.molds.openings.MIN_POUR_OPENING_MM`), so a passage a pour can run through
#: spans at least two voxels. Our choice.
VOXEL_MM = 0.5
#: The smallest pocket reported (mm^3): eight voxels, a bubble of ~1.2 mm. A lone voxel is the
#: grid's noise on a ceiling that slopes within a layer. Our choice.
MIN_POCKET_MM3 = 8 * VOXEL_MM**3
#: The most voxels a part with pockets is looked at again with (memory: one byte each), and
#: the finest pitch then, as a fraction of the first.
_FINE_VOXELS = 4.0e7
#: The most voxels a region's first look uses: past it the pitch grows (0.65 mm for the fish
#: tail's 150 mm body); any pocket then is looked at finer.
_COARSE_VOXELS = 3.0e6
_FINEST = 4


#: A ceiling within this of level (deg) holds a film of air: it does not slope to an edge the
#: bubble would rise along. Our choice.
LEVEL_CEILING_DEG = 5.0
#: The least level ceiling reported (mm^2): a 5 x 5 mm patch. Our choice.
MIN_CEILING_MM2 = 25.0
#: A face this close under a region's top is its free surface, not a ceiling (mm).
_FREE_SURFACE_MM = 0.5


@dataclass(frozen=True)
class LevelCeiling:
    """A level face over a pour's liquid (a sheet's, a core's or the mold's underside), joined
    sideways to the top, so the voxel analysis traps nothing there; as the level rises under
    it all at once, a film of air can stay."""

    area_mm2: float
    height_mm: float
    #: a point just above the ceiling's largest face (in the solid above it)
    probe_mm: tuple[float, float, float]


def level_ceilings(
    region: Solid, min_area_mm2: float = MIN_CEILING_MM2, level_deg: float = LEVEL_CEILING_DEG
) -> list[LevelCeiling]:
    """The level ceilings over a pour filling ``region`` (+z up), largest first: connected
    faces whose outward normal is within ``level_deg`` of +z, below the region's top, of
    ``min_area_mm2`` or more. What :func:`air_pockets` leaves out (module docstring)."""
    import trimesh

    if region.is_empty:
        return []
    mesh = region.to_trimesh()
    normals, centres = mesh.face_normals, mesh.triangles_center
    top = float(mesh.bounds[1][2])
    level = (normals[:, 2] >= np.cos(np.radians(level_deg))) & (
        centres[:, 2] < top - _FREE_SURFACE_MM
    )
    faces = np.nonzero(level)[0]
    if faces.size == 0:
        return []
    adjacent = mesh.face_adjacency
    both = level[adjacent[:, 0]] & level[adjacent[:, 1]]
    out = []
    for group in trimesh.graph.connected_components(adjacent[both], nodes=faces, min_len=1):
        group = np.asarray(group)
        area = float(mesh.area_faces[group].sum())
        if area < min_area_mm2:
            continue
        big = group[int(np.argmax(mesh.area_faces[group]))]
        probe = centres[big] + normals[big] * 0.05
        out.append(
            LevelCeiling(
                area_mm2=area,
                height_mm=float(np.average(centres[group, 2], weights=mesh.area_faces[group])),
                probe_mm=(float(probe[0]), float(probe[1]), float(probe[2])),
            )
        )
    return sorted(out, key=lambda c: -c.area_mm2)


@dataclass(frozen=True)
class AirPocket:
    """One trapped bubble: its volume, where its top is and how tall it is."""

    volume_mm3: float
    top_mm: tuple[float, float, float]
    height_mm: float  # from its top down to the level that seals it


def rasterize(solid: Solid, pitch: float = VOXEL_MM) -> tuple[np.ndarray, np.ndarray]:
    """Voxels of ``solid`` (``grid[k, j, i]``: the cell centred at ``origin + (i, j, k) pitch``
    is inside), from one slice per layer and even-odd scan lines through the cell centres."""
    if not (isinstance(pitch, int | float) and pitch > 0):
        raise ValidationError(f"pitch = {pitch!r}: must be > 0 mm", parameter="pitch", value=pitch)
    lo, hi = solid.bounds
    n = np.maximum(np.ceil((hi - lo) / pitch).astype(int), 1)
    origin = lo + 0.5 * pitch
    xs, ys, zs = (origin[a] + pitch * np.arange(n[a]) for a in range(3))
    starts, ends, layer = [], [], []
    for k, z in enumerate(zs):
        for ring in solid.manifold.slice(float(z)).to_polygons():
            ring = np.asarray(ring, float)
            starts.append(ring)
            ends.append(np.concatenate([ring[1:], ring[:1]]))
            layer.append(np.full(len(ring), k))
    if not starts:
        return np.zeros((n[2], n[1], n[0]), bool), origin
    a, b, layer = np.concatenate(starts), np.concatenate(ends), np.concatenate(layer)
    # the scan lines each edge crosses: y in [y_min, y_max), so every crossing counts once
    y_lo, y_hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    first = np.searchsorted(ys, y_lo, side="left")
    count = np.searchsorted(ys, y_hi, side="left") - first
    e = np.repeat(np.arange(len(a)), count)
    r = np.arange(e.size) - np.repeat(np.cumsum(count) - count, count) + first[e]
    t = (ys[r] - a[e, 1]) / (b[e, 1] - a[e, 1])
    x = a[e, 0] + t * (b[e, 0] - a[e, 0])
    # each crossing flips every cell centre right of it on its row: odd count = inside
    row = layer[e] * n[1] + r
    cell = row * (n[0] + 1) + np.searchsorted(xs, x, side="right")
    flips = np.bincount(cell, minlength=n[2] * n[1] * (n[0] + 1)).astype(np.uint8) & 1
    flips = flips.reshape(n[2], n[1], n[0] + 1)[:, :, :-1]
    grid = np.bitwise_xor.accumulate(flips, axis=2).view(bool)
    return grid, origin


_CUBE = np.ones((3, 3, 3), bool)  # 26-connected: a diagonal step is a way out for air


def _trapped(grid: np.ndarray) -> np.ndarray:
    """Mask of the trapped voxels of ``grid`` (one connected region), its top layer open."""
    layers = np.nonzero(grid.any(axis=(1, 2)))[0]
    trapped = np.zeros_like(grid)
    if layers.size == 0:
        return trapped
    top = int(layers[-1])
    # a voxel whose column is region all the way up to the top sees the sky: open. Only the
    # others, under some ceiling ("shadowed"), can hold air, so each layer is looked at in the
    # box of its and the next layer's shadowed voxels, one voxel wider: a way out of the box
    # passes a voxel that sees the sky.
    holes = ~grid[: top + 1]
    covered = np.zeros_like(holes)
    covered[:-1] = np.logical_or.accumulate(holes[:0:-1], axis=0)[::-1]
    shadowed = grid[: top + 1] & covered
    any_shadow = shadowed.any(axis=(1, 2))
    if not any_shadow.any():
        return trapped
    parent: list[int] = [0]  # union-find over window components; 0 = no component
    opened: list[bool] = [False]

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    n_j, n_i = grid.shape[1:]
    above = None  # the layer above: its labels, their box's corner, their union-find ids
    for k in range(int(np.nonzero(any_shadow)[0][-1]), -1, -1):
        if not any_shadow[k]:
            above = None
            continue
        j, i = np.nonzero(shadowed[k] | shadowed[k + 1])
        j0, j1 = max(int(j.min()) - 1, 0), min(int(j.max()) + 2, n_j)
        i0, i1 = max(int(i.min()) - 1, 0), min(int(i.max()) + 2, n_i)
        # this layer with the one above, 26-connected; a component holding a voxel that sees
        # the sky is open, and it joins the components of the layer above that it touches
        window = grid[k : k + 2, j0:j1, i0:i1]
        stacked, count = ndimage.label(window, structure=_CUBE)
        sky = window & ~shadowed[k : k + 2, j0:j1, i0:i1]
        first = len(parent)
        ids = np.arange(first, first + count)
        parent.extend(ids.tolist())
        opened.extend((np.bincount(stacked[sky], minlength=count + 1)[1:] > 0).tolist())
        if above is not None:
            labels, (a_j, a_i), above_ids = above
            mine = np.zeros((j1 - j0, i1 - i0), int)  # the above labels, in this box
            lo_j, hi_j = max(j0, a_j), min(j1, a_j + labels.shape[0])
            lo_i, hi_i = max(i0, a_i), min(i1, a_i + labels.shape[1])
            mine[lo_j - j0 : hi_j - j0, lo_i - i0 : hi_i - i0] = labels[
                lo_j - a_j : hi_j - a_j, lo_i - a_i : hi_i - a_i
            ]
            width = above_ids.size + 1
            pairs = np.nonzero(np.bincount((stacked[1] * width + mine).ravel()))[0]
            for lab, up in zip((pairs // width).tolist(), (pairs % width).tolist(), strict=True):
                if lab == 0 or up == 0:
                    continue
                ra, rb = find(first + lab - 1), find(int(above_ids[up - 1]))
                if ra != rb:
                    parent[rb] = ra
                    opened[ra] = opened[ra] or opened[rb]
        open_now = np.array([True] + [opened[find(i)] for i in ids.tolist()], bool)
        trapped[k, j0:j1, i0:i1] = ~open_now[stacked[0]]
        above = (stacked[0], (j0, i0), ids)
    return trapped


def air_pockets(
    region: Solid, pitch: float = VOXEL_MM, min_volume_mm3: float = MIN_POCKET_MM3
) -> list[AirPocket]:
    """The bubbles a pour filling ``region`` from its top would trap, largest first (each
    connected part of ``region`` filled through its own top). A part is first looked at with
    ``pitch``, coarser where its box would hold more than :data:`_COARSE_VOXELS` voxels; a part
    with pockets is looked at again at half the pitch, down to a quarter of ``pitch`` (up to
    :data:`_FINE_VOXELS` voxels), and the finest grid's pockets are the answer: a wall thinner
    than a voxel breaks into cells that touch nowhere, a false seal that a finer grid closes."""
    pockets: list[AirPocket] = []
    for piece in region.components():
        if piece.volume <= 0:
            continue  # a void inside a region (an insert), not a region
        # a large region's grid is kept to _COARSE_VOXELS; a pocket found refines it anyway
        coarse = float(np.cbrt(np.prod(piece.extents + pitch) / _COARSE_VOXELS))
        fine = max(pitch, coarse)
        found = _pockets(piece, fine, min_volume_mm3)
        while (
            found
            and fine / 2 >= pitch / _FINEST
            and np.prod(piece.extents / fine * 2 + 1) <= _FINE_VOXELS
        ):
            fine /= 2
            found = _pockets(piece, fine, min_volume_mm3)
        pockets += found
    return sorted(pockets, key=lambda p: -p.volume_mm3)


def _pockets(piece: Solid, pitch: float, min_volume_mm3: float) -> list[AirPocket]:
    grid, origin = rasterize(piece, pitch)
    trapped = _trapped(grid)
    labels, count = ndimage.label(trapped, structure=_CUBE)
    if count == 0:
        return []
    sizes = ndimage.sum_labels(trapped, labels, index=np.arange(1, count + 1))
    boxes = ndimage.find_objects(labels)
    out = []
    for lab in np.nonzero(sizes * pitch**3 >= min_volume_mm3)[0] + 1:
        box = boxes[lab - 1]
        k, j, i = np.nonzero(labels[box] == lab)
        k, j, i = k + box[0].start, j + box[1].start, i + box[2].start
        high = int(np.argmax(k))
        top = origin + pitch * np.array([i[high], j[high], k[high]], float)
        out.append(
            AirPocket(
                volume_mm3=float(k.size * pitch**3),
                top_mm=(float(top[0]), float(top[1]), float(top[2])),
                height_mm=float((k.max() - k.min() + 1) * pitch),
            )
        )
    return out
