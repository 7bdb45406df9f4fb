"""The preview rasterizer: coverage, depth and nearest-wins are exact; layers blend by
opacity; a rendered solid covers its projected area."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.preview import (
    SUPERSAMPLE,
    Layer,
    Raster,
    _composite,
    _panel_image,
    rasterize_layer,
    render_png,
    view_basis,
)
from fabkit.solid import Solid

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _square(x0, y0, x1, y1, z0=0.0, gz=(0.0, 0.0)):
    """Two triangles covering [x0, x1] x [y0, y1] on the plane z = z0 + gz . (x, y)."""
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    z = z0 + corners @ np.asarray(gz, float)
    v = np.column_stack([corners, z])
    return np.array([[v[0], v[1], v[2]], [v[0], v[2], v[3]]])


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 20),
    st.integers(0, 20),
    st.integers(1, 15),
    st.integers(1, 15),
    st.floats(-2, 2),
    st.floats(-2, 2),
)
def test_a_square_covers_exactly_its_pixels_at_the_plane_depth(x0, y0, w, h, gx, gy):
    """Pixel centres at (i + 0.5, j + 0.5): a square from x0 + 0.2 to x0 + w + 0.2 holds the
    centres i = x0 .. x0 + w - 1, and each pixel's depth is the plane's at its centre."""
    raster = rasterize_layer(
        _square(x0 + 0.2, y0 + 0.2, x0 + w + 0.2, y0 + h + 0.2, 1.0, (gx, gy)),
        np.array([0.5, 0.5]),
        (40, 40),
    )
    expected = np.zeros((40, 40), bool)
    expected[y0 : y0 + h, x0 : x0 + w] = True
    assert (raster.covered == expected).all()
    j, i = np.nonzero(expected)
    np.testing.assert_allclose(
        raster.depth[expected], 1.0 + gx * (i + 0.5) + gy * (j + 0.5), rtol=1e-12, atol=1e-9
    )
    assert (raster.shade[expected] == 0.5).all()


def test_the_nearest_triangle_wins_whatever_the_order():
    far = _square(0, 0, 10, 10, 1.0)
    near = _square(5, 0, 15, 10, 2.0)
    for tris, shades in (
        (np.concatenate([far, near]), np.array([0.1, 0.1, 0.9, 0.9])),
        (np.concatenate([near, far]), np.array([0.9, 0.9, 0.1, 0.1])),
    ):
        r = rasterize_layer(tris, shades, (10, 20))
        assert (r.shade[:, :5] == 0.1).all() and (r.shade[:, 5:15] == 0.9).all()
        assert not r.covered[:, 15:].any()


def test_edge_on_and_off_screen_triangles_draw_nothing():
    edge_on = np.array([[[1, 1, 0], [5, 5, 1], [9, 9, 2]]], float)
    off = _square(-30, -30, -20, -20)
    r = rasterize_layer(np.concatenate([edge_on, off]), np.ones(3), (10, 10))
    assert not r.covered.any()


def test_layers_blend_far_to_near_by_opacity():
    size = (1, 2)
    far = Raster(np.array([[1.0, 1.0]]), np.array([[1.0, 1.0]]))
    near = Raster(np.array([[2.0, -np.inf]]), np.array([[1.0, 0.0]]))
    colors = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    image = _composite([far, near], colors, np.array([1.0, 0.25]))
    # pixel 0: red, then a quarter of blue over it; pixel 1: red alone
    np.testing.assert_allclose(image[0, 0], [0.75, 0.0, 0.25], atol=1e-6)
    np.testing.assert_allclose(image[0, 1], [1.0, 0.0, 0.0], atol=1e-6)
    # listed the other way round, the same picture: depth orders, not the list
    swapped = _composite([near, far], colors[::-1], np.array([0.25, 1.0]))
    np.testing.assert_allclose(swapped, image, atol=1e-6)
    assert image.shape == (*size, 3)


def test_an_opaque_box_seen_head_on_covers_its_face():
    """Looking down +z (elevation 90 deg) at a 10 x 20 mm box: its covered area, in mm^2 at
    the panel's scale, is the top face's 200 mm^2 to within the pixels along its outline."""
    basis = view_basis(90.0, -90.0)
    image, scale = _panel_image([Layer(Solid.box((10, 20, 5)), "red")], basis, (100, 120))
    white = np.all(image > 0.999, axis=2)
    area = (~white).sum() / scale**2
    outline_px = 2 * (10 + 20) * scale
    assert area == pytest.approx(200.0, abs=outline_px / scale**2)


def test_view_basis_is_right_handed_and_orthonormal():
    for elev, azim in ((24.0, -58.0), (0.0, 0.0), (-40.0, 130.0)):
        right, up, toward = view_basis(elev, azim)
        basis = np.array([right, up, toward])
        np.testing.assert_allclose(basis @ basis.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(np.cross(right, up), toward, atol=1e-12)
    right, up, toward = view_basis(0.0, 0.0)  # from +x: y to the right, z up
    np.testing.assert_allclose([right, up, toward], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)


def test_render_png_draws_panels_and_an_empty_one():
    import matplotlib.image

    cube = Layer(Solid.box((10, 10, 10)), "tab:blue", 0.5)
    data = render_png([("a cube", [cube]), ("nothing", [Layer(Solid.empty(), "red")])], dpi=50)
    assert data[:8] == PNG_MAGIC
    pixels = matplotlib.image.imread(io.BytesIO(data))
    assert pixels.shape[1] == round(2 * 4.2 * 50)
    # the cube's half-transparent blue shows in the left panel only
    blue = (pixels[..., 2] > pixels[..., 0] + 0.1).any(axis=0)
    assert blue[: pixels.shape[1] // 2].any() and not blue[pixels.shape[1] // 2 :].any()
    assert SUPERSAMPLE >= 1


def test_chunks_draw_what_one_pass_draws(monkeypatch):
    import fabkit.preview as preview

    rng = np.random.default_rng(1)
    tris = rng.uniform(0, 40, (300, 3, 3))
    shade = rng.uniform(0, 1, 300)
    whole = rasterize_layer(tris, shade, (40, 40))
    monkeypatch.setattr(preview, "_CHUNK", 50)
    chunked = rasterize_layer(tris, shade, (40, 40))
    assert whole.covered.sum() > 1000
    np.testing.assert_array_equal(chunked.depth, whole.depth)
    np.testing.assert_array_equal(chunked.covered, whole.covered)
    same = whole.covered & (chunked.shade == whole.shade)
    assert same.sum() >= 0.999 * whole.covered.sum()  # ties between equal depths may differ
