import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.errors import GeometryError
from fabkit.solid import Solid, float32_vertex_ids, min_gap, rounded_box


def test_box_volume_and_bounds():
    b = Solid.box((10, 20, 30), center=(1, 2, 3))
    assert b.volume == pytest.approx(6000.0)
    np.testing.assert_allclose(b.bounds, [[-4, -8, -12], [6, 12, 18]])


def test_cylinder_volume_converges_to_pi_r2_h():
    exact = math.pi * 2.0**2 * 5.0
    coarse = Solid.cylinder(2.0, 5.0, segments=12).volume
    fine = Solid.cylinder(2.0, 5.0, segments=256).volume
    assert abs(fine - exact) < abs(coarse - exact)
    assert fine == pytest.approx(exact, rel=1e-3)


def test_cylinder_axis_and_base():
    c = Solid.cylinder(1.0, 10.0, axis="x", base=(5, 0, 0))
    np.testing.assert_allclose(c.bounds, [[5, -1, -1], [15, 1, 1]], atol=1e-6)


def test_booleans_are_algebra():
    a = Solid.box((2, 2, 2))
    b = Solid.box((2, 2, 2), center=(1, 0, 0))
    assert (a + b).volume == pytest.approx(12.0)
    assert (a - b).volume == pytest.approx(4.0)
    assert (a & b).volume == pytest.approx(4.0)
    # inclusion-exclusion
    assert (a + b).volume == pytest.approx(a.volume + b.volume - (a & b).volume)


def test_empty_results_are_empty_solids():
    a = Solid.box((1, 1, 1))
    far = Solid.box((1, 1, 1), center=(10, 0, 0))
    inter = a & far
    assert inter.is_empty and inter.volume == 0.0
    with pytest.raises(GeometryError, match="empty"):
        inter.check("probe")


def test_rounded_box_volume_matches_formula():
    # Steiner's formula for the inner box dilated by a ball of radius r
    a, b, c, r = 10.0, 6.0, 4.0, 1.0
    inner = (a - 2 * r, b - 2 * r, c - 2 * r)
    steiner = (
        inner[0] * inner[1] * inner[2]
        + 2 * r * (inner[0] * inner[1] + inner[1] * inner[2] + inner[0] * inner[2])
        + math.pi * r**2 * sum(inner)
        + 4.0 / 3.0 * math.pi * r**3
    )
    solid = rounded_box((0, 0, 0), (a, b, c), r, segments=96)
    assert solid.volume == pytest.approx(steiner, rel=3e-3)
    np.testing.assert_allclose(solid.extents, [a, b, c], atol=1e-3)


def test_rounded_rect_profile_area():
    w, h, r = 10.0, 4.0, 1.0
    prof = Solid.rounded_rect_profile(w, h, r, segments=256)
    x, y = prof[:, 0], prof[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area == pytest.approx(w * h - (4 - math.pi) * r**2, rel=1e-3)
    assert area > 0  # counter-clockwise


def test_extrude_axes_map_profile():
    prof = Solid.rounded_rect_profile(4.0, 2.0, 0.0)
    along_x = Solid.extrude(prof, 10.0, axis="x")
    np.testing.assert_allclose(along_x.bounds, [[0, -2, -1], [10, 2, 1]], atol=1e-9)


def test_to_trimesh_is_watertight_and_consistent():
    solid = Solid.box((3, 3, 3)) - Solid.cylinder(1.0, 5.0, base=(0, 0, -2.5))
    mesh = solid.to_trimesh()
    mesh.merge_vertices()
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(solid.volume, rel=1e-6)  # float32 vertices
    assert solid.genus == 1


def test_from_arrays_rejects_open_mesh():
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2]])  # one face missing
    with pytest.raises(GeometryError, match="not a closed solid"):
        Solid.from_arrays(verts, faces, "tetra")


def test_min_gap_between_boxes():
    a = Solid.box((1, 1, 1))
    b = Solid.box((1, 1, 1), center=(3.25, 0, 0))
    assert min_gap(a, b) == pytest.approx(2.25, abs=1e-6)


def test_without_slivers_keeps_voids():
    outer = Solid.box((10, 10, 10))
    hollow = outer - Solid.box((4, 4, 4))
    clean = hollow.without_slivers()
    assert clean.volume == pytest.approx(hollow.volume)


def test_shell_volumes_sign_outer_surfaces_and_voids():
    hollow = Solid.box((10, 10, 10)) - Solid.box((4, 4, 4))
    apart = hollow + Solid.box((1, 2, 3), center=(20, 0, 0))
    assert sorted(apart.shell_volumes()) == pytest.approx([-64.0, 6.0, 1000.0])
    assert apart.shell_volumes().sum() == pytest.approx(apart.volume)


def test_without_slivers_drops_hairline_shells_and_voids_only():
    hairline = Solid.box((1e-2, 1e-2, 1e-2))  # 1e-6 mm^3
    body = Solid.box((10, 10, 10)) - Solid.box((4, 4, 4))
    dirty = body - hairline.translate((3.0, 3.0, 3.0)) + hairline.translate((20.0, 0.0, 0.0))
    assert len(dirty.shell_volumes()) == 4
    clean = dirty.without_slivers()
    assert sorted(clean.shell_volumes()) == pytest.approx([-64.0, 1000.0])
    # kept vertex for vertex: the rebuilt solid is the body at double precision
    assert np.array_equal(np.sort(clean.bounds, axis=None), np.sort(body.bounds, axis=None))
    assert clean.volume == pytest.approx(body.volume, abs=1e-9)
    clean.check("clean")


def test_invalid_primitives_raise():
    with pytest.raises(GeometryError):
        Solid.box((1, 0, 1))
    with pytest.raises(GeometryError):
        Solid.cylinder(0.0, 1.0)
    with pytest.raises(GeometryError, match="axis"):
        Solid.cylinder(1.0, 1.0, axis="w")


def test_edge_touching_union_is_caught_as_stl_defect():
    """Two cubes sharing only an edge are a valid manifold for the kernel, but an STL reader
    that merges vertices by position sees an edge with four faces."""
    touching = Solid.box((1, 1, 1)) + Solid.box((1, 1, 1), center=(1, 1, 0))
    assert touching.stl_edge_defects() > 0
    with pytest.raises(GeometryError, match="defective edges"):
        touching.check("pair")
    assert Solid.box((1, 1, 1)).stl_edge_defects() == 0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.sampled_from([-0.0, 0.0, 1.0, 1.0 + 2e-8, -3.5, 65.0, 65.000001])] * 3),
        min_size=1,
        max_size=40,
    )
)
def test_float32_vertex_ids_partition_like_np_unique(points):
    """The fast merge of vertices by float32 position groups exactly as np.unique does,
    -0.0 with 0.0 and values one float32 apart kept apart."""
    verts = np.array(points, float)
    _, expected = np.unique(verts.astype(np.float32), axis=0, return_inverse=True)
    ids = float32_vertex_ids(verts)
    expected = expected.reshape(-1)
    # the same partition: equal ids exactly where the reference ids are equal
    assert ((ids[:, None] == ids[None]) == (expected[:, None] == expected[None])).all()
    assert ids.max() + 1 == len(np.unique(expected))


def _edge_defects_by_counting(solid: Solid) -> int:
    """stl_edge_defects as first written: np.unique of the float32 vertices and the edges."""
    verts, faces = solid.arrays()
    _, ids = np.unique(verts.astype(np.float32), axis=0, return_inverse=True)
    tri = ids.reshape(-1)[faces]
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    directed = directed[directed[:, 0] != directed[:, 1]]
    n = int(ids.max()) + 1
    uniq, counts = np.unique(directed[:, 0] * n + directed[:, 1], return_counts=True)
    unmatched = np.sum(~np.isin(uniq, directed[:, 1] * n + directed[:, 0]))
    collapsed = sum(np.sum(tri[:, a] == tri[:, b]) for a, b in ((0, 1), (1, 2), (2, 0)))
    return int(np.sum(counts > 1) + unmatched + collapsed)


def test_edge_defects_count_as_the_reference_does():
    touching = Solid.box((1, 1, 1)) + Solid.box((1, 1, 1), center=(1, 1, 0))
    three = touching + Solid.box((1, 1, 1), center=(0, 1, 1))
    collapsing = _tetra_with_split_edge(2e-6).translate((60.0, 60.0, 60.0))
    for solid in (touching, three, collapsing, Solid.box((1, 1, 1)), Solid.sphere(2.0)):
        assert solid.stl_edge_defects() == _edge_defects_by_counting(solid)
    assert touching.stl_edge_defects() > 0 and collapsing.stl_edge_defects() > 0


def test_rod_with_end_fillet_matches_pappus():
    r, length, f = 1.4, 40.0, 0.7
    rod = Solid.rod(r, length, end_fillet=f, axis="x", segments=256)
    removed = f * f * (1 - math.pi / 4)
    centroid_radius = r - f * (10 - 3 * math.pi) / (3 * (4 - math.pi))
    exact = math.pi * r * r * length - 2 * math.pi * centroid_radius * removed
    assert rod.volume == pytest.approx(exact, rel=5e-4)
    np.testing.assert_allclose(rod.bounds, [[0, -r, -r], [length, r, r]], atol=1e-6)
    assert rod.stl_edge_defects() == 0


def test_extrude_outline_with_hole_of_other_length():
    outer = Solid.rounded_rect_profile(10.0, 6.0, 0.0)
    angle = np.linspace(0, 2 * np.pi, 33)[:-1][::-1]  # clockwise hole
    hole = np.column_stack([np.cos(angle), np.sin(angle)])
    solid = Solid.extrude([outer, hole], 2.0)
    hole_area = 0.5 * 32 * np.sin(2 * np.pi / 32)
    assert solid.volume == pytest.approx((60.0 - hole_area) * 2.0, rel=1e-9)
    assert solid.genus == 1


def test_rounded_box_hull_never_leaves_coincident_vertices():
    """A size found by the geometry stress run (ribbed slot, 16 segments): the kernel's hull of
    the eight corner spheres came out with two vertices at one position, so an STL reader would
    have merged them into non-manifold edges; rounded_box now rebuilds such a hull."""
    r = 0.20264748989486997
    lo, hi = (18.4, -8.484375, 3.75 - 2 * r), (19.4, 8.484375, 5.75)
    box = rounded_box(lo, hi, r, segments=16)
    assert box.stl_edge_defects() == 0
    box.check("rounded box")
    # and the volume stays the rounded box's (sharp box minus the rounded-off edges and corners)
    sharp = np.prod(np.subtract(hi, lo))
    assert 0.97 * sharp < box.volume < sharp


def _tetra_with_split_edge(gap: float) -> Solid:
    """A tetrahedron whose edge (0,0,0)-(10,0,0) carries two extra vertices ``gap`` mm apart
    at x = 5: closed and manifold, with a micro edge like those booleans leave."""
    v = [[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10], [5, 0, 0], [5 + gap, 0, 0]]
    faces = [[2, 1, 5], [2, 5, 4], [2, 4, 0], [3, 0, 4], [3, 4, 5], [3, 5, 1], [0, 3, 2], [1, 2, 3]]
    return Solid.from_arrays(np.array(v, float), np.array(faces), "split tetrahedron")


def test_for_stl_collapses_micro_edges_that_float32_would_merge():
    solid = _tetra_with_split_edge(2e-6)
    assert solid.stl_edge_defects() == 0  # distinct float32 values near x = 5 ...
    moved = solid.translate((60.0, 60.0, 60.0))
    assert moved.stl_edge_defects() > 0  # ... but one value near x = 65
    clean = moved.for_stl()
    assert clean.stl_edge_defects() == 0
    clean.check("cleaned")
    assert clean.volume == pytest.approx(moved.volume, rel=1e-9)


def test_for_stl_keeps_features_above_its_tolerance():
    """A 0.01 mm step is ~1e4 float32 ulps at these coordinates: it is a feature, kept."""
    base = Solid.box((10.0, 10.0, 10.0), center=(100.0, 0.0, 0.0))
    step = Solid.box_between((104.0, -1.0, -1.0), (105.01, 1.0, 1.0))
    solid = base + step
    clean = solid.for_stl()
    assert len(clean.arrays()[0]) == len(solid.arrays()[0])
    assert clean.volume == pytest.approx(solid.volume, rel=1e-12)
    np.testing.assert_array_equal(clean.bounds, solid.bounds)
    assert Solid.empty().for_stl().is_empty


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-500.0, 500.0, allow_nan=False), min_size=3, max_size=3),
    st.lists(st.floats(1e-3, 300.0, allow_nan=False), min_size=3, max_size=3),
)
def test_box_between_puts_its_faces_exactly_at_the_corners(lo, size):
    """A face placed on another solid's face must land on that very float: a centred box moved
    to (lo + hi) / 2 was up to 3 ulps off (slivers in fuzzed finger and ribbed molds)."""
    lo = np.array(lo)
    hi = lo + np.array(size)
    box = Solid.box_between(lo, hi)
    verts = np.asarray(box.manifold.to_mesh64().vert_properties)[:, :3]  # the kernel's float64
    np.testing.assert_array_equal(box.bounds, [lo, hi])
    for axis in range(3):
        assert set(np.unique(verts[:, axis])) <= {lo[axis], hi[axis]}


def test_rounded_box_hull_has_no_zero_area_triangles():
    """Only the spheres' outward octants are hulled: the kernel's hull of whole spheres kept
    the inner ones' vertices on its long edges as zero-area triangles spanning the box (this
    one is a fuzzed ribbed segment's feed channel, whose slot walls then cut them into vertex
    pairs ~1e-7 mm apart)."""
    r = 0.2801772400318035
    lo, hi = (1.9148008637790817, 11.6, 3.189645519936393), (35.88519913622092, 12.6, 4.75)
    box = rounded_box(lo, hi, r, segments=48)
    verts, faces = box.arrays()
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert area.min() > 1e-6
    # and it is the same solid: the box minus its rounded-off edges and corners
    ext = np.subtract(hi, lo)
    edges = (4 - np.pi) * r**2 * (ext.sum() - 6 * r)  # 4 edges per axis, r^2 (1 - pi/4) each
    corners = 8 * (r**3 - np.pi * r**3 / 6)  # 8 corner cubes minus their sphere octants
    assert box.volume == pytest.approx(np.prod(ext) - edges - corners, rel=2e-3)


AXES = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)]


def _vertices64(solid):
    return np.asarray(solid.manifold.to_mesh64().vert_properties, float)[:, :3]


@pytest.mark.parametrize("d", AXES)
def test_stretched_lengthens_a_prism_and_keeps_its_outline(d):
    """The end face moves along d; the volume grows by area x distance; no outline vertex moves
    sideways (the pin of a 'form' bore is the bore's own polygon, vertex for vertex)."""
    d = np.asarray(d)
    axis = "xyz"[int(np.argmax(np.abs(d)))]
    prof = Solid.rounded_rect_profile(12.0, 8.0, 2.0, 36) + np.array([0.3, -0.7])
    prism = Solid.extrude(prof, 10.0, axis=axis, offset=-4.0)
    span = _vertices64(prism) @ d
    mouth = float(span.max())
    longer = prism.stretched(d, mouth, mouth + 7.5)
    assert longer.volume == pytest.approx(prism.volume * (10.0 + 7.5) / 10.0, rel=1e-12)
    side = [i for i in range(3) if d[i] == 0]
    before = {tuple(v) for v in _vertices64(prism)[:, side]}
    after = {tuple(v) for v in _vertices64(longer)[:, side]}
    assert before == after
    assert float((_vertices64(longer) @ d).min()) == float(span.min())  # the floor stays put


def test_stretched_refuses_a_face_that_is_not_the_end():
    box = Solid.box_between((0, 0, 0), (10, 2, 2))
    with pytest.raises(GeometryError, match="not the solid's end"):
        box.stretched((1.0, 0.0, 0.0), 0.0, 5.0)  # the face at x = 0 moved into the box
    with pytest.raises(GeometryError, match="no vertex lies on the plane"):
        box.stretched((1.0, 0.0, 0.0), 4.0, 12.0)
    with pytest.raises(GeometryError, match="unit 3-vector"):
        box.stretched((2.0, 0.0, 0.0), 10.0, 12.0)


@given(
    r=st.floats(0.5, 6.0),
    grow=st.floats(-0.3, 0.3),
    start=st.floats(-20.0, 0.0),
    length=st.floats(0.5, 30.0),
)
@settings(max_examples=25, deadline=None)
def test_prism_along_sweeps_the_outline_grown_by_the_offset(r, grow, start, length):
    """The projection of a cylinder along its axis is its polygon: the prism's section has the
    polygon's area grown by the mitred offset (perimeter x offset to first order), and the
    prism spans exactly start..stop along the direction (here -x)."""
    n = 32
    cyl = Solid.cylinder(r, 5.0, axis="x", base=(3.0, 1.0, -2.0), segments=n)
    d = (-1.0, 0.0, 0.0)
    pin = cyl.prism_along(d, start, start + length, grow=grow)
    lo, hi = pin.bounds
    assert -hi[0] == pytest.approx(start, abs=1e-9)
    assert -lo[0] == pytest.approx(start + length, abs=1e-9)
    area0 = 0.5 * n * r**2 * math.sin(2 * math.pi / n)
    perim = 2 * n * r * math.sin(math.pi / n)
    # a mitred offset of a regular n-gon adds perimeter * g + n g^2 tan(pi/n)
    area = area0 + perim * grow + n * grow**2 * math.tan(math.pi / n)
    assert pin.volume / length == pytest.approx(area, rel=1e-6)
    centre = (lo[1:] + hi[1:]) / 2
    np.testing.assert_allclose(centre, [1.0, -2.0], atol=r * 0.02)


def test_prism_along_an_oblique_direction_sweeps_the_section_normal_to_it():
    """A box turned so its long axis lies along an oblique unit d: seen along d its outline is
    its 3 x 2 end face, and the prism spans exactly start..stop along d."""
    d = np.array([1.0, 2.0, 2.0]) / 3.0
    long_box = Solid.box_between((-1.5, -1.0, 0.0), (1.5, 1.0, 10.0))
    # rotate +z onto d: columns are an orthonormal frame whose third column is d
    e1 = np.cross([0.0, 0.0, 1.0], d)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    turn = np.eye(4)
    turn[:3, :3] = np.column_stack([e1, e2, d])
    tilted = long_box.transform(turn)
    prism = tilted.prism_along(tuple(d), -4.0, 6.0, grow=0.25)
    # rel 1e-7: the kernel snaps cross-section coordinates to its grid (Solid.extrude)
    assert prism.volume == pytest.approx((3.0 + 0.5) * (2.0 + 0.5) * 10.0, rel=1e-7)
    span = np.asarray(prism.manifold.to_mesh64().vert_properties)[:, :3] @ d
    assert span.min() == pytest.approx(-4.0, abs=1e-9) and span.max() == pytest.approx(
        6.0, abs=1e-9
    )


@given(
    axis=st.sampled_from(["x", "y", "z"]),
    w=st.floats(5.0, 80.0),
    h=st.floats(5.0, 80.0),
    t=st.floats(0.1, 1.0),
    turn=st.floats(-180.0, 180.0),
)
@settings(max_examples=25, deadline=None)
def test_sheet_outline_lies_flat_whatever_way_the_sheet_stands(axis, w, h, t, turn):
    """The laser-cut outline of a sheet with a hole, standing along any axis and turned about
    it: its area is the sheet's face (volume / thickness), the hole a loop of its own, the
    outline at the origin. An edge-on projection (the fish tail's centre constraint was a
    160 x 0.5 mm strip) fails all three."""
    k = "xyz".index(axis)
    plate = Solid.extrude(Solid.rounded_rect_profile(w, h, 1.0, 32), t, axis=axis)
    base = np.zeros(3)
    base[k] = -1.0
    hole = Solid.cylinder(0.2 * min(w, h), t + 2.0, axis=axis, base=tuple(base), segments=32)
    degrees = np.zeros(3)
    degrees[k] = turn
    sheet = (plate - hole).rotate(degrees).translate((3.0, -7.0, 11.0))
    loops = sheet.sheet_outline()
    signed = [
        0.5 * float(np.sum(x * np.roll(y, -1) - y * np.roll(x, -1)))
        for x, y in (q.T for q in loops)
    ]
    assert len(loops) == 2 and sorted(np.sign(signed)) == [-1.0, 1.0]
    assert sum(signed) == pytest.approx(sheet.volume / t, rel=1e-6)
    corner = np.min([q.min(axis=0) for q in loops], axis=0)
    assert corner == pytest.approx([0.0, 0.0], abs=1e-9)
