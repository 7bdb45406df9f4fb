"""The augmented model's rigid chain in an independent rigid-body library, for cross-checks.

:func:`pinocchio_terms` builds the 24-joint RPPR DH chain of Table 6.1 (standard DH
``Rz(theta) Tz(d) Rx(alpha)``, all ``a = 0``) in Pinocchio and returns B, C, G and J projected
by ``J_m`` exactly as eq. 6.10 does, so that tests and ``benchmarks/bench_dynamics.py`` can
compare them with :class:`fabkit.control.dynamics.AugmentedModel`. Pinocchio (PyPI ``pin``) is
a development extra, not a dependency of fabkit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fabkit.control.dynamics import (
    AugmentedModel,
    augmented_map,
    dh_base,
    map_jacobian,
    map_jacobian_dot,
)

__all__ = ["pinocchio_chain", "pinocchio_terms"]

#: One segment of Table 6.1: joint kind and the link's DH twist alpha; the point mass rides on
#: the second joint (as in the roboticstoolbox chain of the tests).
_RPPR = (("R", np.pi / 2), ("P", 0.0), ("P", -np.pi / 2), ("R", 0.0))


def _pinocchio():
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the Pinocchio cross-check needs the optional package 'pin' (pip install pin)"
        ) from exc
    return pinocchio


def pinocchio_chain(model: AugmentedModel):
    """The RPPR chain of ``model`` as a ``pinocchio.Model``: each joint is placed at the
    previous link's ``Rx(alpha)`` and turns about (RZ) or slides along (PZ) its own z."""
    pin = _pinocchio()
    chain = pin.Model()
    chain.gravity.linear = np.array([*model.gravity, 0.0])
    base = dh_base(model.base_angle)
    placement = pin.SE3(base[:3, :3], base[:3, 3])
    parent = 0
    for mass in model.masses:
        for i, (kind, alpha) in enumerate(_RPPR):
            joint = pin.JointModelRZ() if kind == "R" else pin.JointModelPZ()
            parent = chain.addJoint(parent, joint, placement, f"j{chain.njoints}")
            m = float(mass) if i == 1 else 0.0
            chain.appendBodyToJoint(
                parent, pin.Inertia(m, np.zeros(3), np.zeros((3, 3))), pin.SE3.Identity()
            )
            placement = pin.SE3(pin.utils.rotate("x", alpha), np.zeros(3))
    return chain


def pinocchio_terms(model: AugmentedModel, q, dq) -> dict[str, Callable[[], np.ndarray]]:
    """Callables for ``B``, ``C``, ``G`` and ``J`` of ``model`` at ``(q, dq)`` computed by
    Pinocchio on the chain (CRBA, Coriolis matrix, generalized gravity, joint Jacobian) and
    projected per eq. 6.10 (``C`` with the ``B_xi dJ_m/dt`` term)."""
    pin = _pinocchio()
    chain = pinocchio_chain(model)
    data = chain.createData()
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    xi = augmented_map(q, model.lengths)
    jm = map_jacobian(q, model.lengths)
    tip = chain.njoints - 1

    def inertia() -> np.ndarray:
        upper = pin.crba(chain, data, xi)  # Pinocchio fills the upper triangle
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis() -> np.ndarray:
        c_xi = pin.computeCoriolisMatrix(chain, data, xi, jm @ dq)
        return jm.T @ (inertia() @ map_jacobian_dot(q, dq, model.lengths) + c_xi @ jm)

    def jacobian() -> np.ndarray:
        pin.computeJointJacobians(chain, data, xi)
        j = pin.getJointJacobian(chain, data, tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return j[:2] @ jm

    return {
        "B": lambda: jm.T @ inertia() @ jm,
        "C": coriolis,
        "G": lambda: jm.T @ pin.computeGeneralizedGravity(chain, data, xi),
        "J": jacobian,
    }
