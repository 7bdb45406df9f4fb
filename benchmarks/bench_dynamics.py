"""Augmented-model dynamics timings beside roboticstoolbox-python (and Pinocchio), in one run.

Run: ``python benchmarks/bench_dynamics.py``. roboticstoolbox-python and Pinocchio are optional
(not fabkit dependencies); a missing one is reported as n/a.

B, C, G, J of the six-segment arm of thesis 7.2.1.1 (0.175 m, 0.13 kg per segment, hanging):
fabkit's projected model (eq. 6.10) versus roboticstoolbox's ``inertia``, ``coriolis``,
``gravload`` and ``jacob0`` on the same 24-joint RPPR DH chain (Table 6.1) at ``xi = m(q)``
(projected by J_m as well, included in rtb's time). The results are checked equal. fabkit's
figures are its compiled kernel's (control/_pcc_kernel.c) when it is built; the numpy path's
``terms()`` is printed beside them. Issue 6's
targets: at least 20x faster than roboticstoolbox-python; one Cartesian impedance control step
(6.35) under 100 us (the thesis' MATLAB loop: 16.9-19.9 ms); ``fabkit reproduce fig7-6`` (20
frequencies x 120 s, both controllers) under 2 minutes on 2 cores (``--workers 2``, run as a
subprocess; ``--no-fig`` skips it).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.timing import best_of
from fabkit.control.dynamics import (
    KERNEL,
    AugmentedModel,
    augmented_map,
    dh_base,
    map_jacobian,
    map_jacobian_dot,
)

N, L, MASS = 6, 0.175, 0.13
TARGET_RATIO = 20.0
TARGET_CONTROL_STEP_S = 100e-6
TARGET_FIG7_6_S = 120.0


def rtb_robot(model: AugmentedModel):
    import roboticstoolbox as rtb

    links = []
    for mass in model.masses:
        links += [
            rtb.RevoluteDH(alpha=np.pi / 2),
            rtb.PrismaticDH(m=mass, r=[0, 0, 0]),
            rtb.PrismaticDH(alpha=-np.pi / 2),
            rtb.RevoluteDH(),
        ]
    return rtb.DHRobot(links, base=dh_base(model.base_angle), gravity=[*model.gravity, 0.0])


def rtb_terms(robot, model: AugmentedModel, q, dq):
    xi = augmented_map(q, model.lengths)
    jm = map_jacobian(q, model.lengths)
    return {
        "B": lambda: jm.T @ robot.inertia(xi) @ jm,
        "C": lambda: (
            jm.T
            @ (
                robot.inertia(xi) @ map_jacobian_dot(q, dq, model.lengths)
                + robot.coriolis(xi, jm @ dq) @ jm
            )
        ),
        "G": lambda: jm.T @ robot.gravload(xi),
        "J": lambda: robot.jacob0(xi)[:2] @ jm,
    }


def main() -> None:
    model = AugmentedModel(np.full(N, L), np.full(N, MASS), 0.5, 2.0, base_angle=-np.pi / 2)
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1, 1, N), rng.normal(size=N)
    ours = {
        "B": lambda: model.B(q),
        "C": lambda: model.C(q, dq),
        "G": lambda: model.G(q),
        "J": lambda: model.J(q),
    }
    try:
        peer = rtb_terms(rtb_robot(model), model, q, dq)
    except ImportError:
        peer = None
    try:
        from fabkit.control.dynamics_peers import pinocchio_terms

        pin_peer = pinocchio_terms(model, q, dq)
    except ImportError:
        pin_peer = None
    print(
        f"augmented model, n = {N} segments (24-joint RPPR chain), best of 5; "
        f"fabkit's kernel: {KERNEL}"
    )
    print(f"{'term':<6}{'fabkit':>12}{'rtb':>14}{'ratio':>10}   equal")
    for name, fn in ours.items():
        t_ours = best_of(fn)
        if peer is None:
            print(f"{name:<6}{t_ours * 1e6:>10.1f} us{'n/a':>14}")
            continue
        t_peer = best_of(peer[name], repeat=3 if name == "C" else 5)
        equal = np.allclose(fn(), peer[name](), rtol=1e-10, atol=1e-12)
        flag = (
            "" if t_peer / t_ours >= TARGET_RATIO else f"  (below the {TARGET_RATIO:.0f}x target)"
        )
        print(
            f"{name:<6}{t_ours * 1e6:>10.1f} us{t_peer * 1e6:>12.1f} us{t_peer / t_ours:>9.1f}x"
            f"   {equal}{flag}"
        )
    t_all = best_of(lambda: model.terms(q, dq))
    if peer is not None:
        t_rtb = sum(best_of(peer[k], repeat=3) for k in "BCGJ")
        print(
            f"{'all':<6}{t_all * 1e6:>10.1f} us{t_rtb * 1e6:>12.1f} us{t_rtb / t_all:>9.1f}x"
            "   (terms(): B, C, G, J and dJ/dt from one pass, vs the sum of rtb's four)"
        )
    if KERNEL == "compiled":
        t_np = best_of(lambda: model.numpy_terms(q, dq))
        print(
            f"{'numpy':<6}{t_np * 1e6:>10.1f} us   (the numpy path, what runs without a C "
            f"compiler: terms() {t_np / t_all:.0f}x slower than the kernel)"
        )
    if pin_peer is None:
        print("pinocchio: not installed (pip install pin): n/a")
    else:
        print(
            f"{'term':<6}{'fabkit':>12}{'pinocchio':>14}{'ours/pin':>10}   equal   (target <= 2x)"
        )
        for name, fn in ours.items():
            t_ours, t_pin = best_of(fn), best_of(pin_peer[name])
            equal = np.allclose(fn(), pin_peer[name](), rtol=1e-9, atol=1e-12)
            flag = "" if t_ours / t_pin <= 2.0 else "  (slower than 2x Pinocchio)"
            print(
                f"{name:<6}{t_ours * 1e6:>10.1f} us{t_pin * 1e6:>12.1f} us"
                f"{t_ours / t_pin:>9.1f}x   {equal}{flag}"
            )
    tau = np.zeros(N)
    f_tip = np.array([0.1, 0.0])
    fd = best_of(lambda: model.forward_dynamics(q, dq, tau, f_tip))
    print(f"forward_dynamics (eq. 6.18): {fd * 1e6:.1f} us")
    print(f"{'case':<46}{'ours':>12}{'target':>12}")
    step = control_step_time(model)
    missed = "" if step < TARGET_CONTROL_STEP_S else "  MISSED"
    print(
        f"{'Cartesian impedance step (6.35-6.38 + 6.6)':<46}{step * 1e6:>9.1f} us"
        f"{TARGET_CONTROL_STEP_S * 1e6:>9.0f} us{missed}"
    )
    if "--no-fig" not in sys.argv:
        wall = fig7_6_wall_time()
        print(
            f"{'fabkit reproduce fig7-6 --workers 2 (full)':<46}{wall:>10.1f} s"
            f"{TARGET_FIG7_6_S:>10.0f} s{'' if wall < TARGET_FIG7_6_S else '  MISSED'}"
        )


def control_step_time(model: AugmentedModel) -> float:
    """One (6.35) step in contact (integral action on) at a bent configuration."""
    from fabkit.control.model_control import CartesianImpedanceController, ContactInfo

    ctrl = CartesianImpedanceController(model, 3.0, 3.0, 3.0)
    q, dq = np.full(N, 0.1), np.full(N, 0.2)
    contact = ContactInfo.from_normal([-1.0, 0.0])
    return best_of(lambda: ctrl(q, dq, [0.4, -0.5], 0.01, contact))


def fig7_6_wall_time() -> float:
    """Wall time [s] of the full ``fabkit reproduce fig7-6 --workers 2`` in a subprocess."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "fabkit.cli.main", "reproduce", "fig7-6", "--workers", "2"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
