"""Preview time: fabkit's z-buffer rasterizer beside matplotlib's 3D polygons (the peer).

Run: ``python benchmarks/bench_preview.py``. For the default pleated lost-wax mold set and the
fish tail's, draws the assembled view of every stage both ways at the same figure size and
dpi and prints the seconds of each, the triangles drawn and the ratio (peer / ours; over 1
means ours is faster). The peer is what ``fabkit.preview`` did before: one
``Poly3DCollection`` per layer with the same flat shading, in a 3D axes. Both write a PNG to
memory; matplotlib is imported before timing.
"""

from __future__ import annotations

import io

import matplotlib
import numpy as np

from benchmarks.timing import best_of
from fabkit.actuators import get_morphology
from fabkit.molds import REGISTRY
from fabkit.molds.build_preview import CAST_COLOR, MOLD_ALPHA, ROLE_COLORS, SOLID_ALPHA
from fabkit.molds.buildsheet import stages_in_order
from fabkit.preview import AMBIENT, LIGHT, Layer, render_png

matplotlib.use("Agg")

CASES = ("pleated", "fish_tail")


def peer_png(panels, elev=24.0, azim=-58.0, panel_size=(4.2, 3.4), dpi=110) -> bytes:
    """The same panels as matplotlib 3D polygons, flat-shaded by the same light."""
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(panel_size[0] * len(panels), panel_size[1]), dpi=dpi)
    for index, (title, layers) in enumerate(panels, start=1):
        ax = fig.add_subplot(1, len(panels), index, projection="3d")
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for layer in layers:
            verts, faces = layer.solid.arrays()
            tris = verts[faces]
            n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            shade = AMBIENT + (1 - AMBIENT) * np.clip(n @ LIGHT, 0.0, 1.0)
            base = np.array(matplotlib.colors.to_rgb(layer.color))
            colors = np.column_stack([np.outer(shade, base), np.full(len(shade), layer.alpha)])
            ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, linewidths=0))
            lo, hi = np.minimum(lo, verts.min(0)), np.maximum(hi, verts.max(0))
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.view_init(elev=elev, azim=azim)
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def panels_of(morphology: str):
    m = get_morphology(morphology)
    ms = REGISTRY["lost-wax"].make(m.build(m.params_class()))
    panels = []
    for stage in stages_in_order(ms):
        layers = [
            Layer(
                p.assembled,
                ROLE_COLORS[p.role],
                MOLD_ALPHA if p.role in ("mold", "core-mold") else SOLID_ALPHA,
            )
            for p in ms.stage_parts(stage)
        ]
        if stage == "cast":
            layers.append(Layer(ms.cast, CAST_COLOR, SOLID_ALPHA))
        panels.append((stage, layers))
    for _, layers in panels:
        for layer in layers:
            layer.solid.manifold.status()  # evaluate the lazy solids outside the timing
    return panels


def main() -> None:
    import matplotlib.pyplot  # noqa: F401  (imported once, outside the timings)

    header = f"{'mold set':<12}{'panels':>7}{'triangles':>11}{'ours s':>9}{'peer s':>9}{'ratio':>7}"
    print(header)
    print("-" * len(header))
    for morphology in CASES:
        panels = panels_of(morphology)
        tris = sum(layer.solid.triangle_count for _, layers in panels for layer in layers)
        ours = best_of(lambda p=panels: render_png(p), repeat=3, min_time=0.5)
        peer = best_of(lambda p=panels: peer_png(p), repeat=2, min_time=0.5)
        print(
            f"{morphology:<12}{len(panels):>7}{tris:>11}{ours:>9.3f}{peer:>9.3f}{peer / ours:>7.1f}"
        )
    print("ratio = peer / ours (over 1: ours is faster); the same figure size and dpi")


if __name__ == "__main__":
    main()
