"""Plots of planar arms, environments and plans (PNG bytes and GIF animations)."""

from __future__ import annotations

import io

import numpy as np

from .envelope import HullModel, arm_hull
from .environment import Environment
from .ik import ArmKinematics


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    return plt, fig, ax


def _draw_arm(ax, q, arm: ArmKinematics, hull: HullModel, alpha=1.0, color="C3"):
    left, right, backbone = arm_hull(q, arm.lengths, hull, arm.base_angle)
    ax.plot(backbone[:, 0], backbone[:, 1], color=color, lw=1.5, alpha=alpha)
    ax.plot(left[:, 0], left[:, 1], color="c", lw=0.8, alpha=alpha)
    ax.plot(right[:, 0], right[:, 1], color="b", lw=0.8, alpha=alpha)
    ax.plot(backbone[-1, 0], backbone[-1, 1], "o", color="purple", ms=3, alpha=alpha)


def plan_png(env: Environment, plans, arm: ArmKinematics, hull: HullModel) -> bytes:
    """Fig. 5-4 style: walls, waypoints and the arm at every planned step of every plan."""
    plt, fig, ax = _figure()
    ax.plot(env.points[:, 0], env.points[:, 1], "k.", ms=1.5)
    for k, plan in enumerate(plans):
        ax.plot(
            plan.waypoints[:, 0], plan.waypoints[:, 1], "x", color=f"C{k}", ms=4, label=plan.goal
        )
        for i, step in enumerate(plan.steps):
            _draw_arm(ax, step.q, arm, hull, alpha=0.25 + 0.75 * (i + 1) / len(plan.steps))
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(env.name)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def plan_gif(env: Environment, plan, arm: ArmKinematics, hull: HullModel) -> bytes:
    """Animate one plan, a frame per waypoint: the GIF's bytes (Pillow writes to a file, so
    through a private temporary directory)."""
    import tempfile
    from pathlib import Path

    from matplotlib.animation import FuncAnimation, PillowWriter

    plt, fig, ax = _figure()
    pts = env.points
    pad = 0.05
    lo = np.minimum(pts.min(0), -0.05) - pad
    hi = np.maximum(pts.max(0), 0.05) + pad

    def frame(i):
        ax.cla()
        ax.set_aspect("equal")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.plot(pts[:, 0], pts[:, 1], "k.", ms=1.5)
        ax.plot(plan.waypoints[: i + 1, 0], plan.waypoints[: i + 1, 1], "x", color="C0")
        _draw_arm(ax, plan.steps[i].q, arm, hull)
        ax.set_title(f"{plan.goal}: waypoint {i + 1}/{len(plan.steps)}")

    anim = FuncAnimation(fig, frame, frames=len(plan.steps))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plan.gif"
        anim.save(path, writer=PillowWriter(fps=3))
        data = path.read_bytes()
    plt.close(fig)
    return data


def grasp_png(plan, arm: ArmKinematics, hull: HullModel, q_start, obj, radius) -> bytes:
    """Fig. 5-6 style: approach circles, approach configurations and the object."""
    import matplotlib.patches as mpatches

    plt, fig, ax = _figure()
    _draw_arm(ax, np.asarray(q_start), arm, hull, color="k")
    for r in plan.radii:
        ax.add_patch(mpatches.Circle(obj, r, fill=False, color="g", lw=0.5))
    for q in plan.q:
        _draw_arm(ax, q, arm, hull, alpha=0.6, color="b")
    ax.add_patch(mpatches.Circle(obj, radius, color="c"))
    ax.autoscale_view()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()
