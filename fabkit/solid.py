"""The one boundary module for the geometry engine (manifold3d).

A :class:`Solid` is an immutable wrapper over ``manifold3d.Manifold`` whose operators read like
algebra: ``a + b`` (union), ``a - b`` (difference), ``a & b`` (intersection). All lengths are in
millimetres. Every constructor checks the kernel's status and raises
:class:`~fabkit.errors.GeometryError` naming the operation; empty results are empty solids,
never ``None``. Conversion to trimesh (``process=False``) happens only here.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import manifold3d as m3d
import numpy as np

from fabkit.errors import GeometryError

#: Default number of segments used for a full circle.
DEFAULT_SEGMENTS = 48

#: Fillets smaller than this (mm) are built sharp: no printer resolves them, and spheres this
#: small collapse to coincident vertices once meshes are stored as float32.
MIN_FILLET_MM = 0.02

#: An STL stores coordinates as IEEE single precision: two vertices closer than about
#: ``eps32 * |x|`` become one on disk. :meth:`Solid.for_stl` collapses edges shorter than this
#: many float32 ulps of the solid's largest coordinate (8 ulps is ~6e-5 mm at 60 mm, three
#: orders below any printer's resolution).
STL_COLLAPSE_ULPS = 8
_FLOAT32_EPS = float(np.finfo(np.float32).eps)


#: What the kernel raises for a failed operation: manifold3d 4 raises ``ManifoldError`` where 3
#: returned a manifold with an error status (both are turned into GeometryError here).
_KERNEL_ERRORS: tuple[type[BaseException], ...] = tuple(
    e for e in (getattr(m3d, "ManifoldError", None),) if e is not None
)


def _checked(manifold: m3d.Manifold, what: str) -> m3d.Manifold:
    status = manifold.status()
    if status != m3d.Error.NoError:
        raise GeometryError(f"{what} failed in the geometry kernel: {status.name}")
    return manifold


@dataclass(frozen=True, eq=False)
class Solid:
    """A closed, consistently oriented solid in millimetres (immutable)."""

    manifold: m3d.Manifold

    # ---- construction -------------------------------------------------------------------
    @staticmethod
    def empty() -> Solid:
        return Solid(m3d.Manifold())

    @staticmethod
    def box(size: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0)) -> Solid:
        """Axis-aligned box of ``size`` (x, y, z) centred at ``center``."""
        sx, sy, sz = (float(v) for v in size)
        if min(sx, sy, sz) <= 0:
            raise GeometryError(f"box size must be positive, got {tuple(size)}")
        cube = m3d.Manifold.cube((sx, sy, sz), center=True)
        return Solid(_checked(cube.translate(tuple(map(float, center))), "box"))

    @staticmethod
    def box_between(lo: Sequence[float], hi: Sequence[float]) -> Solid:
        """Axis-aligned box spanning corners ``lo`` to ``hi``, its faces at exactly those
        coordinates. (A centred box of size ``hi - lo`` moved to ``(lo + hi) / 2`` has them a few
        ulps off, so a face placed on another solid's face at ``lo`` or ``hi`` left slivers: a
        fuzzed finger's base block bottom sat 3 ulps above the base layer's top.)"""
        lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
        if np.any(hi_a - lo_a <= 0):
            raise GeometryError(f"box size must be positive, got {tuple(hi_a - lo_a)}")
        unit = m3d.Manifold.cube((1.0, 1.0, 1.0))
        cube = unit.warp_batch(lambda pts: np.where(np.asarray(pts) > 0.5, hi_a, lo_a))
        return Solid(_checked(cube, "box"))

    @staticmethod
    def cylinder(
        radius: float,
        height: float,
        *,
        axis: str = "z",
        base: Sequence[float] = (0.0, 0.0, 0.0),
        segments: int = DEFAULT_SEGMENTS,
        radius_top: float | None = None,
    ) -> Solid:
        """Cylinder (or cone frustum) of ``height`` along ``axis`` starting at ``base``."""
        if radius <= 0 or height <= 0:
            raise GeometryError(
                f"cylinder needs positive radius and height, got {radius}, {height}"
            )
        top = radius if radius_top is None else radius_top
        cyl = m3d.Manifold.cylinder(float(height), float(radius), float(top), int(segments))
        cyl = _orient_z_to(cyl, axis)
        return Solid(_checked(cyl.translate(tuple(map(float, base))), "cylinder"))

    @staticmethod
    def rod(
        radius: float,
        length: float,
        *,
        end_fillet: float = 0.0,
        axis: str = "z",
        base: Sequence[float] = (0.0, 0.0, 0.0),
        segments: int = DEFAULT_SEGMENTS,
    ) -> Solid:
        """Cylinder of ``length`` along ``axis`` from ``base`` whose far end edge is rounded with
        ``end_fillet`` (a revolved profile; 0 gives a plain cylinder, ``radius`` a hemisphere)."""
        f = float(min(end_fillet, radius, length))
        if f < MIN_FILLET_MM:
            return Solid.cylinder(radius, length, axis=axis, base=base, segments=segments)
        arc = np.linspace(0.0, np.pi / 2, max(2, segments // 4) + 1)
        corner = np.column_stack([radius - f + f * np.cos(arc), length - f + f * np.sin(arc)])
        profile = np.vstack([[0.0, 0.0], [radius, 0.0], corner, [0.0, length]])
        keep = np.ones(len(profile), bool)
        keep[1:] = np.linalg.norm(np.diff(profile, axis=0), axis=1) > 1e-9
        section = m3d.CrossSection([np.array(profile[keep], dtype=np.float64)])
        solid = m3d.Manifold.revolve(section, int(segments))
        solid = _orient_z_to(solid, axis).translate(tuple(map(float, base)))
        return Solid(_checked(solid, "rod"))

    @staticmethod
    def sphere(radius: float, center: Sequence[float] = (0, 0, 0), segments: int = 48) -> Solid:
        sph = m3d.Manifold.sphere(float(radius), int(segments))
        return Solid(_checked(sph.translate(tuple(map(float, center))), "sphere"))

    @staticmethod
    def extrude(
        polygons: Sequence[np.ndarray] | np.ndarray,
        height: float,
        *,
        axis: str = "z",
        offset: float = 0.0,
    ) -> Solid:
        """Extrude a planar profile (outer loop and holes, counter-clockwise outer) by ``height``.

        The profile lies in the plane normal to ``axis``; ``offset`` shifts it along the axis.
        Profile coordinates are (u, v) = (x, y) for ``z``, (y, z) for ``x`` and (z, x) for ``y``.

        manifold3d's cross-section snaps profile coordinates to a fine grid (147.3 comes back
        as 147.29999999702), while ``height`` and ``offset`` stay exact: a profile vertex meant
        to lie on another solid's face should be drawn at a round coordinate (0) and the
        extrusion translated there, not drawn at the face's coordinate (see the coincident
        faces convention in docs/architecture.md).
        """
        if isinstance(polygons, np.ndarray) and polygons.ndim == 2:
            loops = [polygons]
        else:
            loops = list(polygons)
        section = m3d.CrossSection([np.ascontiguousarray(p, dtype=np.float64) for p in loops])
        if section.is_empty():
            raise GeometryError("extrude: the profile is empty or degenerate")
        solid = m3d.Manifold.extrude(section, float(height)).translate((0, 0, float(offset)))
        return Solid(_checked(_orient_z_to(solid, axis, cyclic=True), "extrude"))

    @staticmethod
    def rounded_rect_profile(
        width: float, height: float, radius: float, segments: int = DEFAULT_SEGMENTS
    ) -> np.ndarray:
        """Counter-clockwise outline of a centred ``width`` x ``height`` rectangle whose corners
        are rounded with ``radius`` (0 gives sharp corners; ``min/2`` gives a stadium)."""
        r = float(min(radius, width / 2.0, height / 2.0))
        if r <= 1e-9:
            hw, hh = width / 2.0, height / 2.0
            return np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
        per_corner = max(2, round(segments / 4))
        cx, cy = width / 2.0 - r, height / 2.0 - r
        # one corner arc (+x +y, counter-clockwise) and its sign flips: the outline is mirror
        # symmetric bit for bit, so a profile moved to -y is exactly the mirror of one at +y
        ang = np.linspace(0.0, np.pi / 2, per_corner + 1)
        arc = np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)])
        outline = np.vstack([arc[::-1] * (1, -1), arc, arc[::-1] * (-1, 1), arc * (-1, -1)])
        keep = np.ones(len(outline), bool)
        keep[1:] = np.linalg.norm(np.diff(outline, axis=0), axis=1) > 1e-9
        return outline[keep]

    @staticmethod
    def hull_of(solids: Iterable[Solid]) -> Solid:
        return Solid(_checked(m3d.Manifold.batch_hull([s.manifold for s in solids]), "hull"))

    @staticmethod
    def union_all(solids: Iterable[Solid]) -> Solid:
        items = [s.manifold for s in solids if not s.is_empty]
        if not items:
            return Solid.empty()
        return Solid(_checked(m3d.Manifold.batch_boolean(items, m3d.OpType.Add), "union"))

    @staticmethod
    def from_arrays(vertices: np.ndarray, faces: np.ndarray, what: str = "mesh") -> Solid:
        """Solid from a triangle mesh; raises GeometryError if it is not a closed manifold."""
        # fresh owned copies: the binding rejects some views even when they are contiguous
        verts = np.array(vertices, dtype=np.float32, order="C", copy=True)
        tris = np.array(faces, dtype=np.uint32, order="C", copy=True)
        mesh = m3d.Mesh(vert_properties=verts, tri_verts=tris)
        mesh.merge()
        return _closed_solid(mesh, what)

    @staticmethod
    def from_arrays64(vertices: np.ndarray, faces: np.ndarray, what: str = "mesh") -> Solid:
        """Solid from a double-precision triangle mesh whose shared vertices are shared by
        index (as :meth:`arrays` returns them); raises GeometryError unless it is closed."""
        verts = np.array(vertices, dtype=np.float64, order="C", copy=True)
        tris = np.array(faces, dtype=np.uint64, order="C", copy=True)
        return _closed_solid(m3d.Mesh64(vert_properties=verts, tri_verts=tris), what)

    # ---- algebra ------------------------------------------------------------------------
    def __add__(self, other: Solid) -> Solid:
        return Solid(_checked(self.manifold + other.manifold, "union"))

    def __sub__(self, other: Solid) -> Solid:
        return Solid(_checked(self.manifold - other.manifold, "difference"))

    def __and__(self, other: Solid) -> Solid:
        return Solid(_checked(self.manifold ^ other.manifold, "intersection"))

    def cut_all(self, tools: Iterable[Solid]) -> Solid:
        """Subtract many tools at once (one batch union, one difference)."""
        tool = Solid.union_all(tools)
        return self if tool.is_empty else self - tool

    # ---- transforms ---------------------------------------------------------------------
    def translate(self, offset: Sequence[float]) -> Solid:
        return Solid(self.manifold.translate(tuple(map(float, offset))))

    def rotate(self, degrees: Sequence[float]) -> Solid:
        """Rotate by Euler angles in degrees about x, then y, then z (manifold convention)."""
        return Solid(self.manifold.rotate(tuple(map(float, degrees))))

    def mirror(self, normal: Sequence[float]) -> Solid:
        return Solid(self.manifold.mirror(tuple(map(float, normal))))

    def scale(self, factors: Sequence[float] | float) -> Solid:
        f = (float(factors),) * 3 if np.isscalar(factors) else tuple(map(float, factors))
        return Solid(self.manifold.scale(f))

    def transform(self, matrix: np.ndarray) -> Solid:
        """Apply a 4x4 (or 3x4) homogeneous transform."""
        mat = np.asarray(matrix, float)[:3, :4]
        return Solid(_checked(self.manifold.transform(mat), "transform"))

    def stretched(self, direction: Sequence[float], at: float, to: float) -> Solid:
        """This solid with every vertex on the plane ``x . direction = at`` moved along
        ``direction`` to ``x . direction = to`` (unit ``direction``): lengthens a prism whose
        end face lies in that plane and keeps its outline vertex for vertex (the vertices are
        moved, not rebuilt). Vertices within 1e-9 mm of the plane count as on it. The face
        must be the solid's end face toward ``to`` (every other vertex on the far side of the
        plane), so the moved face cannot fold through the rest."""
        d = unit_vector(direction, "stretched")
        span = np.asarray(self.manifold.to_mesh64().vert_properties, dtype=np.float64)[:, :3] @ d
        off = span[np.abs(span - at) > 1e-9]
        if not np.any(np.abs(span - at) <= 1e-9):
            raise GeometryError(f"stretched: no vertex lies on the plane at {at!r}")
        if np.any((off - at) * (to - at) > 0):
            raise GeometryError(
                f"stretched: the face at {at!r} is not the solid's end toward {to!r}"
            )

        def move(v: np.ndarray) -> np.ndarray:
            s = v @ d
            on = np.abs(s - at) <= 1e-9
            out = np.array(v, dtype=np.float64, copy=True)
            out[on] += np.outer(to - s[on], d)
            return out

        return Solid(_checked(self.manifold.warp_batch(move), "stretched"))

    def prism_along(
        self, direction: Sequence[float], start: float, stop: float, grow: float = 0.0
    ) -> Solid:
        """The straight prism of this solid's outline seen along unit ``direction`` (its
        projection), grown outward by ``grow`` mm (negative shrinks; mitred corners), from
        ``x . direction = start`` to ``stop``: a pin or a clearance notch for a bore."""
        d = unit_vector(direction, "prism_along")
        if not stop > start:
            raise GeometryError(f"prism_along: stop {stop!r} must exceed start {start!r}")
        frame = _frame_along(d)
        seen = self.manifold.transform(frame[:3, :4]).project()
        section = m3d.CrossSection(seen.to_polygons())  # the positive fill rule
        if grow:
            section = section.offset(float(grow), m3d.JoinType.Miter)
        if section.is_empty():
            raise GeometryError("prism_along: the outline is empty (shrunk away?)")
        prism = m3d.Manifold.extrude(section, float(stop - start)).translate((0, 0, float(start)))
        return Solid(_checked(prism.transform(frame.T[:3, :4]), "prism_along"))

    # ---- measures -----------------------------------------------------------------------
    @cached_property
    def volume(self) -> float:
        """Enclosed volume in mm^3."""
        return float(self.manifold.volume())

    @cached_property
    def surface_area(self) -> float:
        return float(self.manifold.surface_area())

    @cached_property
    def bounds(self) -> np.ndarray:
        """``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` in mm (zeros when empty)."""
        if self.is_empty:
            return np.zeros((2, 3))
        b = self.manifold.bounding_box()
        return np.array([b[:3], b[3:]], float)

    @property
    def extents(self) -> np.ndarray:
        return self.bounds[1] - self.bounds[0]

    @property
    def is_empty(self) -> bool:
        return bool(self.manifold.is_empty())

    @property
    def genus(self) -> int:
        return int(self.manifold.genus())

    @property
    def triangle_count(self) -> int:
        return int(self.manifold.num_tri())

    def sheet_outline(self) -> list[np.ndarray]:
        """The outline (mm) of a sheet as a laser cutter wants it: the projection along the
        thinnest axis of its bounds, turned (not mirrored) to lie in xy, its lower-left corner
        at the origin. One ``(n, 2)`` loop per boundary, holes included."""
        axis = np.eye(3)[int(np.argmin(self.extents))]
        flat = self.transform(turn_to_z(axis))
        loops = [np.asarray(loop, float) for loop in flat.manifold.project().to_polygons()]
        corner = np.min([loop.min(axis=0) for loop in loops], axis=0)
        return [loop - corner for loop in loops]

    def components(self) -> list[Solid]:
        """The connected pieces of this solid, as the kernel splits it (manifold3d 4 keeps a
        void with the piece around it; 3 returned the void as a piece of negative volume)."""
        return [Solid(p) for p in self.manifold.decompose()]

    def shell_volumes(self) -> np.ndarray:
        """Signed volume (mm^3) of each closed surface of this solid: outer surfaces positive,
        the surfaces of voids inside negative (any kernel version)."""
        return self._shells()[3]

    def without_slivers(self, tol: float = 1e-3) -> Solid:
        """This solid without closed surfaces enclosing under ``tol`` mm^3 (hairline shells and
        voids left by booleans along coincident faces); everything else is kept as it is."""
        if self.is_empty:
            return self
        verts, faces, labels, volumes = self._shells()
        keep = np.abs(volumes) >= tol
        if keep.all():
            return self
        kept = faces[keep[labels[faces[:, 0]]]]
        if len(kept) == 0:
            return Solid.empty()
        return Solid.from_arrays64(verts, kept, "solid without slivers")

    def for_stl(self) -> Solid:
        """This solid with its sub-micron edges collapsed, so it stays a closed manifold once
        stored as float32 where it lies (the frame it is written in).

        Booleans of faceted curved surfaces with planes near their ends leave vertex pairs
        ~1e-6 mm apart (a long fillet facet's diagonal crossing a wall right next to its edge);
        moved to larger coordinates they fall into one float32 value and their triangles
        collapse. manifold3d's ``simplify`` removes them, keeping the solid manifold and every
        surface within the tolerance (:data:`STL_COLLAPSE_ULPS` float32 ulps of the largest
        coordinate). Transform a solid first, then call this: the tolerance is for its frame.
        A solid that is already sound there is returned as it is: collapsing edges can fold a
        large, detailed part onto itself, so only the broken ones are touched.
        """
        if self.is_empty or self.stl_edge_defects() == 0:
            return self
        lo, hi = self.bounds
        scale = max(float(np.max(np.abs(lo))), float(np.max(np.abs(hi))), 1.0)
        tol = STL_COLLAPSE_ULPS * _FLOAT32_EPS * scale
        return Solid(_checked(self.manifold.simplify(tol), "simplify"))

    def check(self, name: str = "solid") -> Solid:
        """Raise GeometryError unless this is a non-empty closed, oriented manifold that stays
        closed and oriented when its vertices are merged by position (as an STL reader does)."""
        _checked(self.manifold, name)
        if self.is_empty:
            raise GeometryError(f"{name} is empty")
        if self.volume <= 0:
            raise GeometryError(f"{name} has non-positive volume {self.volume:.6g} mm^3")
        bad = self.stl_edge_defects()
        if bad:
            raise GeometryError(
                f"{name} has {bad} defective edges once vertices are merged by position; "
                "an STL of it would not be a closed, oriented manifold"
            )
        return self

    def stl_edge_defects(self) -> int:
        """Edges that break closedness or orientation after merging vertices by position.

        Each directed edge must occur exactly once and its reverse exactly once. (Two vertices
        at one position joined only at that point, a pinched vertex, is allowed: every edge
        stays shared by two oppositely oriented triangles.) Counted once per solid: ``for_stl``
        and ``check`` both ask.
        """
        return self._stl_edge_defects

    @cached_property
    def _stl_edge_defects(self) -> int:
        verts, faces = self.arrays()
        if len(faces) == 0:
            return 0
        tri = float32_vertex_ids(verts)[faces]
        collapsed = int(
            np.count_nonzero(tri[:, 0] == tri[:, 1])
            + np.count_nonzero(tri[:, 1] == tri[:, 2])
            + np.count_nonzero(tri[:, 2] == tri[:, 0])
        )
        directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        directed = directed[directed[:, 0] != directed[:, 1]]
        if len(directed) == 0:
            return collapsed
        n = int(tri.max()) + 1
        key = np.sort(directed[:, 0] * n + directed[:, 1])
        rev = np.sort(directed[:, 1] * n + directed[:, 0])
        repeat = key[1:] == key[:-1]
        # edges that occur more than once: runs of repeats, each counted once
        duplicated = int(repeat[0]) + int(np.count_nonzero(repeat[1:] & ~repeat[:-1]))
        distinct = key[np.concatenate([[True], ~repeat])]
        found = rev[np.minimum(np.searchsorted(rev, distinct), len(rev) - 1)]
        unmatched = int(np.count_nonzero(found != distinct))
        return duplicated + unmatched + collapsed

    # ---- conversion ---------------------------------------------------------------------
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(vertices (n, 3) float64, faces (m, 3) int64)``."""
        mesh = self.manifold.to_mesh()
        verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
        faces = np.asarray(mesh.tri_verts, dtype=np.int64)
        return verts, faces

    def _shells(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(vertices, faces, shell label per vertex, signed volume per shell)`` at the
        kernel's double precision (:meth:`arrays` goes through the float32 mesh)."""
        mesh = self.manifold.to_mesh64()
        verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
        faces = np.asarray(mesh.tri_verts, dtype=np.int64)
        labels = _shell_labels(len(verts), faces)
        return verts, faces, labels, _shell_volumes(verts, faces, labels)

    def to_trimesh(self):
        """A ``trimesh.Trimesh`` view (``process=False``: vertices and faces kept as made)."""
        import trimesh

        verts, faces = self.arrays()
        return trimesh.Trimesh(vertices=verts, faces=faces, process=False)


def float32_vertex_ids(verts: np.ndarray) -> np.ndarray:
    """Per vertex, one id per distinct float32 position (as an STL reader merges them):
    ``np.unique(verts.astype(np.float32), axis=0, return_inverse=True)``'s partition, in a
    quarter of its time (one lexicographic sort of the coordinates' bit patterns)."""
    v = np.asarray(verts, np.float64).astype(np.float32) + np.float32(0.0)  # -0.0 is 0.0
    bits = v.view(np.uint32)
    order = np.lexsort((bits[:, 2], bits[:, 1], bits[:, 0]))
    ordered = bits[order]
    new = np.ones(len(v), bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    ids = np.empty(len(v), np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids


def _closed_solid(mesh: m3d.Mesh | m3d.Mesh64, what: str) -> Solid:
    """The solid of ``mesh``, or GeometryError unless it is a closed, oriented manifold
    (manifold3d 4 raises where 3 sets a status: both are caught)."""
    try:
        manifold = m3d.Manifold(mesh)
    except _KERNEL_ERRORS as err:
        raise GeometryError(f"{what} is not a closed solid ({err})") from None
    status = manifold.status()
    if status != m3d.Error.NoError:
        raise GeometryError(f"{what} is not a closed solid ({status.name})")
    return Solid(manifold)


def _shell_labels(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """Per vertex, the index of the closed surface (edge-connected triangles) it lies on."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(faces) == 0:
        return np.zeros(n_vertices, np.int64)
    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n_vertices, n_vertices))
    return connected_components(graph, directed=False)[1]


def _shell_volumes(verts: np.ndarray, faces: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Signed enclosed volume of each surface labelled by :func:`_shell_labels` (divergence
    theorem: the sum of v0 . (v1 x v2) / 6 over its triangles)."""
    if len(faces) == 0:
        return np.zeros(0)
    v0, v1, v2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    six = np.einsum("ij,ij->i", v0, np.cross(v1, v2))
    return np.bincount(labels[faces[:, 0]], weights=six, minlength=int(labels.max()) + 1) / 6.0


def _orient_z_to(manifold: m3d.Manifold, axis: str, cyclic: bool = False) -> m3d.Manifold:
    """Rotate a z-aligned manifold so that z maps onto ``axis``.

    With ``cyclic`` the mapping is the cyclic permutation (x, y, z) -> (y, z, x) for ``x`` and
    (x, y, z) -> (z, x, y) for ``y`` so extruded profiles keep a documented (u, v) frame.
    """
    if axis == "z":
        return manifold
    if axis == "x":
        mat = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0]], float)
    elif axis == "y":
        mat = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0]], float)
    else:
        raise GeometryError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    del cyclic  # both call paths use the same right-handed cyclic permutation
    return manifold.transform(mat)


def unit_vector(direction: Sequence[float], what: str) -> np.ndarray:
    """``direction`` as a float array, or a GeometryError naming ``what`` unless it is a unit
    3-vector (to 1e-9)."""
    d = np.asarray(direction, float)
    if d.shape != (3,) or abs(float(np.linalg.norm(d)) - 1.0) > 1e-9:
        raise GeometryError(f"{what}: direction {tuple(d)} must be a unit 3-vector")
    return d


def turn_to_z(direction: Sequence[float]) -> np.ndarray:
    """The rotation (4x4) that turns ``direction`` to +z about ``direction x z`` (Rodrigues),
    or a half turn about x for -z (what lies along x stays along x)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    v = np.cross(d, (0.0, 0.0, 1.0))
    s, c = float(np.linalg.norm(v)), float(d[2])
    turn = np.eye(4)
    if s < 1e-12:
        if c < 0:
            turn[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return turn
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    turn[:3, :3] = np.eye(3) + vx + vx @ vx * ((1.0 - c) / s**2)
    return turn


def _frame_along(d: np.ndarray) -> np.ndarray:
    """A 4x4 rotation taking unit ``d`` to +z (exact signed permutation for an axis)."""
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(d)))] = 1.0
    e1 = np.cross(helper, d)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    frame = np.eye(4)
    frame[:3, :3] = np.array([e1, e2, d])
    return frame


def overlap_volume(a: Solid, b: Solid) -> float:
    """Volume of ``a & b`` in mm^3 (0 for disjoint or touching solids)."""
    return (a & b).volume


#: Finer sphere tessellations (two segments each) tried when a rounded box's hull comes out
#: with coincident vertices (see :func:`rounded_box`).
ROUNDED_BOX_RETRIES = 3
#: A sphere vertex this fraction of the radius past an axis plane still counts as on it (the
#: kernel puts equator vertices at cos(pi / 2) ~ 6e-17 of the radius).
OCTANT_TOL = 1e-12


def rounded_box(
    lo: Sequence[float],
    hi: Sequence[float],
    radius: float,
    segments: int = DEFAULT_SEGMENTS,
) -> Solid:
    """Box from ``lo`` to ``hi`` with every edge and corner rounded by ``radius`` (hull of
    eight spheres); ``radius`` is clipped to half the smallest side, and radii under
    :data:`MIN_FILLET_MM` give a sharp box."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    r = float(min(radius, *(0.5 * (hi_a - lo_a) * 0.999)))
    if r < MIN_FILLET_MM:
        return Solid.box_between(lo_a, hi_a)
    # The hull of eight identical spheres has many exactly coplanar points; for rare sizes the
    # kernel's hull then returns two vertices at one position (an STL reader would merge them
    # into a non-manifold edge). Such a hull is rebuilt with a slightly finer sphere.
    base = max(8, int(segments) // 2 * 2)
    for extra in range(0, 2 * ROUNDED_BOX_RETRIES + 1, 2):
        mesh = m3d.Manifold.sphere(r, base + extra).to_mesh64()
        sphere = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
        # Each corner gives only its outward octant of the sphere: the rest lie on the hull's
        # long edges between two corners (a vertex and its mirror image share two
        # coordinates), and the kernel's hull kept them as zero-area triangles the length of
        # the box, which a wall cutting the box turned into vertex pairs ~1e-7 mm apart (fuzzed
        # ribbed feed channels). The hull of the outward octants is the same solid.
        points = [
            sphere[np.all(sphere * (sx, sy, sz) >= -OCTANT_TOL * r, axis=1)] + (cx, cy, cz)
            for sx, cx in ((-1, lo_a[0] + r), (1, hi_a[0] - r))
            for sy, cy in ((-1, lo_a[1] + r), (1, hi_a[1] - r))
            for sz, cz in ((-1, lo_a[2] + r), (1, hi_a[2] - r))
        ]
        hull = m3d.Manifold.hull_points(np.concatenate(points))
        box = Solid(_checked(hull, "rounded box"))
        if box.stl_edge_defects() == 0:
            return box
    raise GeometryError(
        f"rounded box {lo_a.tolist()}..{hi_a.tolist()} (radius {r:g} mm): no clean hull with "
        f"{base} to {base + 2 * ROUNDED_BOX_RETRIES} sphere segments"
    )


def min_gap(a: Solid, b: Solid, search: float = 64.0) -> float:
    """Smallest distance between the surfaces of two disjoint solids, capped at ``search`` mm.

    The kernel's cost grows with the search radius, so we search 1 mm first and widen only when
    nothing was found.
    """
    radius = 1.0
    while True:
        gap = float(a.manifold.min_gap(b.manifold, radius))
        if gap < radius or radius >= search:
            return min(gap, search)
        radius = min(radius * 2.0, search)
