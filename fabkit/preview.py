"""PNG previews of solids, off-screen. Returns bytes; writing is meshio's job.

Each panel is rendered by a small z-buffer rasterizer in numpy (orthographic view, flat
shading by a fixed light, back faces culled): every layer keeps its front-most surface, and
the layers are blended over each other far to near by their opacity, so a see-through mold
shows the cast inside it. matplotlib only lays out the panels, their titles, a scale bar and
the axes' directions. Drawn as matplotlib 3D polygons instead, a two-panel mold-set figure
takes 1.0-2.0 s against 0.34-0.51 s (``benchmarks/bench_preview.py``).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fabkit.solid import Solid

__all__ = ["Layer", "Raster", "rasterize_layer", "render_png", "view_basis"]


@dataclass(frozen=True)
class Layer:
    """One solid to draw, with its colour and opacity."""

    solid: Solid
    color: str
    alpha: float = 1.0
    label: str | None = None


#: The light's direction (world frame, towards the light) and the shading it gives a face:
#: AMBIENT + (1 - AMBIENT) * max(0, n . light).
LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
AMBIENT = 0.45
#: Samples per pixel along each axis (antialiasing: the image is rendered this much larger and
#: averaged down). 1: at the previews' 110 dpi the edges' steps hardly show, and 2 doubles
#: the time.
SUPERSAMPLE = 1
#: The share of a panel's height kept below the drawing for the scale bar and the axes.
LEGEND_ROWS = 0.16
#: Pixels (at most: scan lines times the bounding box's width) rasterized at once (memory:
#: ~100 bytes each).
_CHUNK = 1_000_000


def view_basis(elev: float, azim: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(right, up, towards the viewer)`` unit vectors of a view from elevation ``elev`` and
    azimuth ``azim`` (degrees, matplotlib's convention: azimuth about +z from +x)."""
    e, a = np.radians(elev), np.radians(azim)
    toward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    return right, np.cross(toward, right), toward


@dataclass(frozen=True)
class Raster:
    """One layer's front-most surface: per pixel its depth towards the viewer (``-inf`` where
    the layer is not) and its shade in [0, 1]; row 0 is the image's top."""

    depth: np.ndarray
    shade: np.ndarray

    @property
    def covered(self) -> np.ndarray:
        return np.isfinite(self.depth)


def rasterize_layer(triangles: np.ndarray, shade: np.ndarray, size: tuple[int, int]) -> Raster:
    """Z-buffer ``triangles`` (``(n, 3, 3)``: pixel column, pixel row from the top, depth
    towards the viewer) with one ``shade`` each into an image of ``size = (rows, cols)``,
    scan line by scan line. A pixel belongs to a triangle when its centre lies inside it
    (edges included), and shows the nearest such triangle."""
    rows, cols = size
    depth = np.full(rows * cols, -np.inf)
    out = np.zeros(rows * cols)
    t = np.asarray(triangles, float)
    if len(t) == 0:
        return Raster(depth.reshape(size), out.reshape(size))
    # the plane z = z_a - (n_x (x - x_a) + n_y (y - y_a)) / n_z of each triangle
    normal = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    first = np.maximum(np.ceil(t[:, :, 1].min(axis=1) - 0.5), 0).astype(np.int64)
    last = np.minimum(np.floor(t[:, :, 1].max(axis=1) - 0.5), rows - 1).astype(np.int64)
    lines = np.maximum(last - first + 1, 0)
    keep = np.nonzero((lines > 0) & (np.abs(normal[:, 2]) > 1e-12))[0]
    # chunks of whole triangles, each of about _CHUNK pixels at most (a triangle larger than
    # that is a chunk of its own)
    width = np.ptp(np.clip(t[keep, :, 0], 0, cols), axis=1) + 2
    cost = np.cumsum(lines[keep] * width)
    cuts = np.searchsorted(cost, np.arange(_CHUNK, cost[-1], _CHUNK)) if keep.size else []
    for part in np.split(keep, np.unique(cuts)):
        if part.size == 0:
            continue
        tri = np.repeat(part, lines[part])
        y = (
            first[tri]
            + np.arange(tri.size)
            - np.repeat(np.cumsum(lines[part]) - lines[part], lines[part])
            + 0.5
        )
        # where the scan line crosses each edge: the span between the outermost crossings
        left = np.full(tri.size, np.inf)
        right = np.full(tri.size, -np.inf)
        for i, j in ((0, 1), (1, 2), (2, 0)):
            y0, y1 = t[tri, i, 1], t[tri, j, 1]
            dy = y1 - y0
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (y - y0) / dy
            crosses = (dy != 0) & (s >= 0) & (s <= 1)
            x = t[tri, i, 0] + s * (t[tri, j, 0] - t[tri, i, 0])
            left = np.where(crosses, np.minimum(left, x), left)
            right = np.where(crosses, np.maximum(right, x), right)
        c0 = np.maximum(np.ceil(left - 0.5 - 1e-9), 0)
        c1 = np.minimum(np.floor(right - 0.5 + 1e-9), cols - 1)
        ok = np.isfinite(c0) & np.isfinite(c1) & (c1 >= c0)
        tri, y, c0 = tri[ok], y[ok], c0[ok].astype(np.int64)
        n = c1[ok].astype(np.int64) - c0 + 1
        tri_px = np.repeat(tri, n)
        x = np.repeat(c0, n) + np.arange(tri_px.size) - np.repeat(np.cumsum(n) - n, n)
        y_px = np.repeat(y, n)
        nv = normal[tri_px]
        a = t[tri_px, 0]
        z = a[:, 2] - (nv[:, 0] * (x + 0.5 - a[:, 0]) + nv[:, 1] * (y_px - a[:, 1])) / nv[:, 2]
        pixel = (y_px - 0.5).astype(np.int64) * cols + x
        np.maximum.at(depth, pixel, z)
        won = z >= depth[pixel]
        out[pixel[won]] = shade[tri_px[won]]
    return Raster(depth.reshape(size), out.reshape(size))


def _composite(rasters: Sequence[Raster], colors: np.ndarray, alphas: np.ndarray) -> np.ndarray:
    """RGB image of the layers' surfaces blended over white, far to near, by opacity."""
    shape = rasters[0].depth.shape
    image = np.ones((shape[0] * shape[1], 3), np.float32)
    covered = np.any([r.covered for r in rasters], axis=0).ravel()
    depth = np.stack([r.depth.ravel()[covered] for r in rasters]).astype(np.float32)
    shades = np.stack([r.shade.ravel()[covered] for r in rasters]).astype(np.float32)
    order = np.argsort(depth, axis=0)  # far (or absent, -inf) first
    deepest = int(np.isfinite(depth).sum(axis=0).max(initial=0))  # most layers on a pixel
    colors, alphas = colors.astype(np.float32), alphas.astype(np.float32)
    blended = np.ones((int(covered.sum()), 3), np.float32)
    for k in range(len(rasters) - deepest, len(rasters)):
        layer = order[k][None]
        here = np.isfinite(np.take_along_axis(depth, layer, axis=0)[0])
        alpha = (alphas[layer[0]] * here)[:, None]
        color = colors[layer[0]] * np.take_along_axis(shades, layer, axis=0)[0][:, None]
        blended += alpha * (color - blended)
    image[covered] = blended
    return image.reshape(*shape, 3)


def _panel_image(layers: Sequence[Layer], basis, pixels: tuple[int, int]):
    """The panel's RGB image and its scale (pixels per mm), or None when nothing is drawn."""
    import matplotlib.colors

    right, up, toward = basis
    view = np.column_stack([right, -up, toward])  # columns: x right, y down, depth
    meshes = []
    for layer in layers:
        if layer.solid.is_empty:
            continue
        verts, faces = layer.solid.arrays()
        tris = verts[faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        front = normals @ toward > 0  # closed, outward-oriented: a back face is hidden
        normals = normals[front] / np.linalg.norm(normals[front], axis=1, keepdims=True)
        shade = AMBIENT + (1.0 - AMBIENT) * np.clip(normals @ LIGHT, 0.0, 1.0)
        meshes.append((tris[front] @ view, shade, layer))
    if not meshes:
        return None
    every = np.concatenate([m[0].reshape(-1, 3) for m in meshes])
    lo, hi = every[:, :2].min(axis=0), every[:, :2].max(axis=0)
    rows, cols = pixels
    margin = 0.04
    drawn = rows * (1 - LEGEND_ROWS)  # the strip below holds the scale bar and the axes
    scale = min(
        cols * (1 - 2 * margin) / max(hi[0] - lo[0], 1e-9),
        drawn * (1 - 2 * margin) / max(hi[1] - lo[1], 1e-9),
    )
    offset = np.array([cols, drawn]) / 2 - scale * (lo + hi) / 2
    fine = (rows * SUPERSAMPLE, cols * SUPERSAMPLE)
    rasters, colors, alphas = [], [], []
    for tris, shade, layer in meshes:
        screen = tris.copy()
        screen[:, :, :2] = (tris[:, :, :2] * scale + offset) * SUPERSAMPLE
        rasters.append(rasterize_layer(screen, shade, fine))
        colors.append(matplotlib.colors.to_rgb(layer.color))
        alphas.append(layer.alpha)
    image = _composite(rasters, np.array(colors), np.array(alphas))
    image = image.reshape(rows, SUPERSAMPLE, cols, SUPERSAMPLE, 3).mean(axis=(1, 3))
    return image, scale


def _scale_bar_mm(mm_per_panel: float) -> float:
    """A round length (1, 2 or 5 x 10^k mm) near a fifth of the panel's width."""
    target = mm_per_panel / 5
    k = np.floor(np.log10(target))
    return float(max(m * 10**k for m in (1, 2, 5) if m * 10**k <= target * 1.5))


def render_png(
    panels: Sequence[tuple[str, Sequence[Layer]]],
    *,
    elev: float = 24.0,
    azim: float = -58.0,
    panel_size: tuple[float, float] = (4.2, 3.4),
    dpi: int = 110,
) -> bytes:
    """Draw each ``(title, layers)`` panel as a shaded view side by side, with a scale bar
    and the directions of x, y and z; PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    basis = view_basis(elev, azim)
    width, height = panel_size
    fig, axes = plt.subplots(
        1, len(panels), figsize=(width * len(panels), height), dpi=dpi, squeeze=False
    )
    pixels = (round(height * dpi * 0.86), round(width * dpi))
    for ax, (title, layers) in zip(axes[0], panels, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_axis_off()
        drawn = _panel_image(layers, basis, pixels)
        if drawn is None:
            continue
        image, scale = drawn
        ax.imshow(image, interpolation="none")
        rows, cols = pixels
        bar = _scale_bar_mm(cols / scale)
        x0, y0 = 0.05 * cols, 0.93 * rows
        ax.plot([x0, x0 + bar * scale], [y0, y0], color="0.2", lw=2, solid_capstyle="butt")
        ax.text(
            x0 + bar * scale / 2,
            y0 - 0.02 * rows,
            f"{bar:g} mm",
            ha="center",
            va="bottom",
            fontsize=7,
            color="0.2",
        )
        centre = np.array([0.88 * cols, 0.93 * rows])
        for axis, name in enumerate("xyz"):
            e = np.eye(3)[axis]
            tip = centre + 0.09 * rows * np.array([e @ basis[0], -(e @ basis[1])])
            arrow = {"arrowstyle": "-|>", "color": "0.3", "lw": 1, "shrinkA": 0, "shrinkB": 0}
            ax.annotate("", tip, centre, arrowprops=arrow)
            label = tip + 0.05 * rows * (tip - centre) / max(np.linalg.norm(tip - centre), 1e-9)
            ax.text(*label, name, fontsize=7, ha="center", va="center", color="0.3")
        ax.set_xlim(0, cols)
        ax.set_ylim(rows, 0)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.92, wspace=0.03)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()
