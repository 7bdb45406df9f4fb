"""The augmented dynamic model of planar PCC soft arms (thesis 6.2, eq. 6.1-6.18).

Each constant-curvature segment is matched by the RPPR rigid chain of Table 6.1 (standard DH,
``theta = q/2, alpha = pi/2 | d = L sin(q/2)/q | d = L sin(q/2)/q, alpha = -pi/2 |
theta = q/2``) carrying the segment's mass as a point at the end of the first prismatic joint,
the chord midpoint. The map ``xi = m(q)`` (eq. 6.3, 6.4), its Jacobian ``J_m`` (eq. 6.7) and
its time derivative are evaluated with series expansions near ``q = 0``. The rigid chain's
``B_xi``, ``C_xi``, ``G_xi`` come from :mod:`fabkit.control.rigid` (CRBA; the Coriolis matrix of
Echeandia and Wensing, which is Christoffel-consistent, so Lemma 1 holds; RNEA at rest) and are
projected by eq. 6.10. The complete model is eq. 6.18::

    B(q) ddq + (C(q, dq) + D) dq + G(q) + K q = tau + J(q)^T f_ext

Fast path. ``B``, ``C``, ``G``, ``J`` (and ``dJ/dt``) evaluate eq. 6.10 with the projection
fused in: the projected twist ``sum_a J_m,ja S_ja`` of segment ``j``'s four joints, evaluated at
each point mass, is column ``j`` of that mass's position Jacobian ``Jp_k``, so for the point
masses of Table 6.1 the CRBA's composite sums become ``B = sum_k m_k Jp_k^T Jp_k``, the
Christoffel-consistent Coriolis matrix ``C = sum_k m_k Jp_k^T dJp_k/dt`` (for point masses
``C_ij = Jp_i . dJp_j/dt`` is exactly ``sum_k Gamma_ijk dq_k``) and ``G = -sum_k m_k Jp_k^T g``.
Planar points are complex numbers, so each is a handful of ``(n,)`` / ``(n, n)`` array
operations for any ``n`` (no per-n code generation). The 24-joint route (:meth:`_chain` with
:mod:`rigid`'s planar CRBA, Coriolis and RNEA, and :meth:`spatial_chain` with the 6-D
algorithms on Table 6.1's DH product) is kept as :meth:`chain_terms` and :meth:`bias_rnea`
(one RNEA pass), the plain reference the tests hold the fast path to.

Compiled kernel. The same fused algorithm is compiled from ``control/_pcc_kernel.c`` when the
package is installed with a C compiler (an optional extension); ``B``, ``C``, ``G``, ``J``,
:meth:`terms` and :meth:`forward_dynamics` then run in it (a Cholesky solve for eq. 6.18), and
:meth:`numpy_terms` is the numpy path they fall back to without it (``KERNEL``: which one).

Frames: the world plane is the one of :func:`fabkit.control.pcc.forward_kinematics` (x, y) with
the arm leaving the origin at ``base_angle`` (0: along +x); the DH chain's base frame is that
plane rotated by ``base_angle + pi/2`` (Table 6.1's chain extends along its -y axis). Gravity is
a 2-vector in the world plane, ``(0, -9.81)`` m/s^2 by default; ``base_angle = -pi/2`` hangs the
arm along gravity as in the thesis' simulations (7.2.1.1). Units SI: m, kg, rad, N m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from fabkit.control import rigid
from fabkit.control.pcc import forward_kinematics, tip_jacobian
from fabkit.errors import ValidationError

try:
    from fabkit.control import _pcc_kernel
except ImportError:  # installed without a C compiler: the numpy path below
    _pcc_kernel = None

if TYPE_CHECKING:
    from fabkit.analysis.impedance import SegmentImpedance

#: which implementation evaluates the model's terms: "compiled" or "numpy"
KERNEL = "numpy" if _pcc_kernel is None else "compiled"
#: what a failed kernel call can raise for input the numpy path would validate (a list, an int
#: array, a wrong length, a non-finite value): the call is retried after :meth:`_q`
_KERNEL_INPUT_ERRORS = (TypeError, ValueError, BufferError)

JOINTS_PER_SEGMENT = 4  # h in eq. 6.2: the RPPR chain of Table 6.1
#: |q/2| below which sin(x)/x and its first two derivatives use their Taylor series (through
#: x^6). At 1e-2 the dropped x^8 terms are below 1e-20 while the closed form of the second
#: derivative loses about eps / x^2 ~ 2e-12 (relative) to cancellation.
_SERIES = 1e-2


def _sinc_derivatives(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sin(x)/x`` and its first and second derivatives, safe at 0."""
    small = np.abs(x) < _SERIES
    if not small.any():
        sn, cs = np.sin(x), np.cos(x)
        x2 = x * x
        return sn / x, (x * cs - sn) / x2, (2 * sn - 2 * x * cs - x2 * sn) / (x2 * x)
    s = np.where(small, 1.0, x)
    sn, cs = np.sin(s), np.cos(s)
    x2 = x * x
    f0 = np.where(small, 1 - x2 / 6 + x2 * x2 / 120 - x2**3 / 5040, sn / s)
    f1 = np.where(small, x * (-1 / 3 + x2 / 30 - x2 * x2 / 840), (s * cs - sn) / s**2)
    f2 = np.where(
        small,
        -1 / 3 + x2 / 10 - x2 * x2 / 168 + x2**3 / 6480,
        (2 * sn - 2 * s * cs - s * s * sn) / s**3,
    )
    return f0, f1, f2


def _half_chord(q: np.ndarray, lengths: np.ndarray):
    """``d(q) = L sin(q/2)/q`` (the prismatic joints of Table 6.1) and ``d'``, ``d''``."""
    f0, f1, f2 = _sinc_derivatives(q / 2.0)
    return lengths * f0 / 2.0, lengths * f1 / 4.0, lengths * f2 / 8.0


def augmented_map(q, lengths) -> np.ndarray:
    """Eq. 6.3-6.4: ``xi = m(q)``, ``(4 n,)`` joint values of the RPPR chains."""
    q = np.asarray(q, dtype=float)
    d, _, _ = _half_chord(q, np.asarray(lengths, dtype=float))
    return np.column_stack([q / 2, d, d, q / 2]).ravel()


def map_jacobian(q, lengths) -> np.ndarray:
    """Eq. 6.7: ``J_m = dm/dq``, ``(4 n, n)`` block diagonal with ``[1/2, L_c, L_c, 1/2]``."""
    q = np.asarray(q, dtype=float)
    _, d1, _ = _half_chord(q, np.asarray(lengths, dtype=float))
    return _block(np.column_stack([np.full_like(q, 0.5), d1, d1, np.full_like(q, 0.5)]))


def map_jacobian_dot(q, dq, lengths) -> np.ndarray:
    """``dJ_m/dt`` along ``dq`` (eq. 6.6), ``(4 n, n)``: ``d''(q_i) dq_i`` on the P joints."""
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    _, _, d2 = _half_chord(q, np.asarray(lengths, dtype=float))
    z = np.zeros_like(q)
    return _block(np.column_stack([z, d2 * dq, d2 * dq, z]))


def _planar(v: np.ndarray) -> np.ndarray:
    """Complex ``(n,)`` planar vectors -> ``(2, n)`` rows ``[x; y]``."""
    out = np.empty((2, v.shape[0]))
    out[0], out[1] = v.real, v.imag
    return out


def _block(cols: np.ndarray) -> np.ndarray:
    n = cols.shape[0]
    out = np.zeros((n, JOINTS_PER_SEGMENT, n))
    out[np.arange(n), :, np.arange(n)] = cols
    return out.reshape(JOINTS_PER_SEGMENT * n, n)


def dh_table(q, lengths) -> dict[str, np.ndarray]:
    """Table 6.1 for all segments at ``q``: joint types and standard DH values (``theta``, ``d``
    include the joint values ``m(q)``), each ``(4 n,)``; masses sit on the second joint's link."""
    xi = augmented_map(q, lengths)
    n = len(np.atleast_1d(q))
    sigma = np.tile([rigid.REVOLUTE, rigid.PRISMATIC, rigid.PRISMATIC, rigid.REVOLUTE], n)
    alpha = np.tile([np.pi / 2, 0.0, -np.pi / 2, 0.0], n)
    rev = sigma == rigid.REVOLUTE
    return {
        "sigma": sigma,
        "a": np.zeros(4 * n),
        "alpha": alpha,
        "theta": np.where(rev, xi, 0.0),
        "d": np.where(rev, 0.0, xi),
    }


def dh_base(base_angle: float = 0.0) -> np.ndarray:
    """The DH chain's base frame in the world (the PCC plane): ``Rz(base_angle + pi/2)``."""
    c, s = np.cos(base_angle + np.pi / 2), np.sin(base_angle + np.pi / 2)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out


def _per_segment(value, n: int, name: str, positive: bool) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    bad = ~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0))
    if np.any(bad):
        rule = "positive" if positive else "non-negative"
        raise ValidationError(
            f"{name} = {arr.tolist()}: every entry must be finite and {rule}",
            parameter=name,
            value=arr.tolist(),
        )
    return arr


class ModelTerms(NamedTuple):
    """The terms of (6.18) at one state: ``B`` ``(n, n)``, ``C`` ``(n, n)`` (or ``None``),
    ``G`` ``(n,)``, the tip Jacobian ``J`` ``(2, n)``, its rate ``J_dot`` (or ``None``) and the
    tip position ``tip`` ``(2,)`` [m] (eq. 6.1)."""

    B: np.ndarray
    C: np.ndarray | None
    G: np.ndarray
    J: np.ndarray
    J_dot: np.ndarray | None
    tip: np.ndarray


@dataclass(frozen=True, eq=False)
class AugmentedModel:
    """The complete model (6.18) of an ``n``-segment planar PCC arm.

    ``lengths`` [m], ``masses`` [kg], ``stiffness`` k_i [N m/rad] and ``damping`` d_i
    [N m s/rad] per segment (scalars broadcast); ``gravity`` [m/s^2] in the world plane.
    Methods take ``q``, ``dq`` of shape ``(n,)``.
    """

    lengths: np.ndarray
    masses: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, -9.81]))
    base_angle: float = 0.0

    def __init__(
        self,
        lengths,
        masses,
        stiffness=0.0,
        damping=0.0,
        gravity: Sequence[float] = (0.0, -9.81),
        base_angle: float = 0.0,
    ) -> None:
        lengths = np.atleast_1d(np.asarray(lengths, dtype=float))
        n = lengths.shape[0]
        if lengths.ndim != 1 or n == 0:
            raise ValidationError("lengths must be a non-empty 1-D sequence", parameter="lengths")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise ValidationError(
                f"gravity = {g.tolist()}: must be a finite 2-vector in the arm's plane (m/s^2)",
                parameter="gravity",
            )
        if not np.isfinite(base_angle):
            raise ValidationError("base_angle must be finite", parameter="base_angle")
        set_ = object.__setattr__
        set_(self, "lengths", _per_segment(lengths, n, "lengths", positive=True))
        set_(self, "masses", _per_segment(masses, n, "masses", positive=True))
        set_(self, "stiffness", _per_segment(stiffness, n, "stiffness", positive=False))
        set_(self, "damping", _per_segment(damping, n, "damping", positive=False))
        set_(self, "gravity", g)
        set_(self, "base_angle", float(base_angle))
        for arr in (self.lengths, self.masses, self.stiffness, self.damping, self.gravity):
            arr.flags.writeable = False
        # constants of the fast path (module docstring), computed once per model
        set_(self, "_half_len", self.lengths / 2.0)
        set_(self, "_quarter_len", self.lengths / 4.0)
        set_(self, "_mass_col", self.masses[:, None])
        set_(self, "_g", complex(g[0], g[1]))
        set_(self, "_base", complex(np.cos(base_angle), np.sin(base_angle)))
        set_(self, "_eighth_len", self.lengths / 8.0)
        set_(self, "_below", np.tri(n, n, -1))  # 1 where mass k lies beyond segment j (k > j)
        set_(self, "_diag", np.arange(n) * (n + 1))  # flat indices of the diagonal
        # the compiled kernel's packed constants (control/_pcc_kernel.c)
        consts = np.concatenate(
            [self.lengths, self.masses, g, [np.cos(base_angle), np.sin(base_angle)]]
        )
        set_(self, "_consts", consts)
        set_(self, "_n", n)
        # the kernel's functions, not its module: builtins pickle by name, so models still pickle
        fast = _pcc_kernel is not None and n <= _pcc_kernel.MAX_SEGMENTS
        set_(self, "_kernel", _pcc_kernel.terms if fast else None)
        set_(self, "_kernel_forward", _pcc_kernel.forward if fast else None)

    @classmethod
    def from_impedance(
        cls,
        lengths,
        masses,
        impedances: Sequence[SegmentImpedance],
        gravity: Sequence[float] = (0.0, -9.81),
        base_angle: float = 0.0,
    ) -> AugmentedModel:
        """K and D from :func:`fabkit.analysis.impedance.segment_impedance` (eq. 6.16-6.17)."""
        lengths = np.broadcast_to(np.asarray(lengths, dtype=float), (len(impedances),))
        k = [imp.stiffness_Nm_per_rad for imp in impedances]
        d = [imp.damping_Nms_per_rad for imp in impedances]
        return cls(lengths, masses, k, d, gravity, base_angle)

    @property
    def n(self) -> int:
        return len(self.lengths)

    # -- the rigid chain in world coordinates ------------------------------------------------

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        # the sum is finite iff every entry is (a list sum is the cheapest check for small n)
        if q.shape != (self.n,):
            raise ValidationError(
                f"q has shape {q.shape}: expected ({self.n},) finite values", parameter="q"
            )
        if not math.isfinite(sum(q.tolist())):
            raise ValidationError(
                f"q = {np.array2string(q, precision=3)}: expected {self.n} finite values",
                parameter="q",
            )
        return q

    def _kin(self, q: np.ndarray, second: bool = False):
        """Complex-plane kinematics at ``q``: half chords ``d`` and ``d'``, ``d''`` (``None``
        unless ``second``), chord directions ``e``, chord midpoints ``c`` (the masses), segment
        ends, all ``(n,)``. ``e_j = e^{i base} z_j^-1 prod_{k<=j} z_k^2`` with ``z = e^{i q/2}``.
        (Written for few, small arrays: every numpy call costs ~0.5 us here, so Python-level
        ``min`` over a list and array methods replace the slower numpy functions.)"""
        x = 0.5 * q
        z = np.exp(1j * x)
        if min(map(abs, x.tolist())) < _SERIES:
            f0, f1, f2 = _sinc_derivatives(x)
        else:
            sn, cs = z.imag, z.real
            f0 = sn / x
            f1 = (cs - f0) / x  # (x cos x - sin x) / x^2
            f2 = (2.0 * (f0 - cs) / (x * x) - f0) if second else None
        e = (z * z).cumprod()
        e *= self._base
        e /= z
        d = self._half_len * f0
        chord = d * e  # half of each chord
        ends = (2.0 * chord).cumsum()
        d2 = self._eighth_len * f2 if second else None
        return d, self._quarter_len * f1, d2, e, ends - chord, ends

    def _jacobians(self, kin):
        """Projected twists at the masses: ``A[k, j]`` = column ``j`` of mass ``k``'s position
        Jacobian (complex, ``(n, n)``), and ``w_j = -i c_j + 2 d'_j e_j`` (the linear part of
        segment ``j``'s projected twist at the origin), so any point ``p`` beyond segment ``j``
        moves with ``i p + w_j`` per unit ``dq_j``; on its own mass segment ``j`` acts only
        through joints 1-2 of Table 6.1: ``u_j = (i d_j / 2 + d'_j) e_j``."""
        d, d1, _, e, c, _ = kin
        ic = 1j * c
        w = 2.0 * d1 * e - ic
        a = ic[:, None] + w
        a *= self._below
        a.ravel()[self._diag] = (0.5j * d + d1) * e
        return a, w

    def _jacobians_dot(self, kin, a, w, dq):
        """``dA/dt`` and ``dw/dt`` along ``dq`` (``kin`` with ``second=True``)."""
        d, d1, d2, e, _, _ = kin
        phi_dot = dq.cumsum() - 0.5 * dq  # rate of the chord angles
        ic_dot = 1j * (a @ dq)  # i dc/dt
        ie_dot = 1j * phi_dot * e  # de/dt
        w_dot = 2.0 * (d2 * dq * e + d1 * ie_dot) - ic_dot
        a_dot = ic_dot[:, None] + w_dot
        a_dot *= self._below
        a_dot.ravel()[self._diag] = (0.5j * d1 + d2) * dq * e + (0.5j * d + d1) * ie_dot
        return a_dot, w_dot

    def _chain(self, q: np.ndarray):
        """Closed-form planar world data of the RPPR chains at ``q``: motion subspaces
        ``[omega, v_x, v_y]`` ``(4n, 3)``, planar inertia rows ``(4n, 4)``, point-mass
        positions ``(n, 2)``, the tip ``(2,)``, the compact ``J_m`` and ``d''``. Equal to the
        DH product of :meth:`spatial_chain` restricted to the plane (see the tests)."""
        n = self.n
        d, d1, d2 = _half_chord(q, self.lengths)
        mid = self.base_angle + np.cumsum(q) - q / 2
        e = np.column_stack([np.cos(mid), np.sin(mid)])  # chord directions
        half = d[:, None] * e
        ends = np.cumsum(2 * half, axis=0)
        starts = ends - 2 * half
        centres = starts + half
        S = np.zeros((n, JOINTS_PER_SEGMENT, 3))
        # revolute joints about z at the segment's start and end: [1, o x z] = [1, o_y, -o_x]
        S[:, 0, 0] = S[:, 3, 0] = 1.0
        S[:, 0, 1], S[:, 0, 2] = starts[:, 1], -starts[:, 0]
        S[:, 3, 1], S[:, 3, 2] = ends[:, 1], -ends[:, 0]
        S[:, 1, 1:] = S[:, 2, 1:] = e  # prismatic joints along the chord
        rows = np.zeros((n, JOINTS_PER_SEGMENT, 4))
        rows[:, 1] = rigid.planar_inertias(self.masses, centres)  # the mass rides on link 2
        jm = np.empty((n, JOINTS_PER_SEGMENT))
        jm[:, 0] = jm[:, 3] = 0.5
        jm[:, 1] = jm[:, 2] = d1
        return S.reshape(-1, 3), rows.reshape(-1, 4), centres, ends[-1], jm, d2

    def spatial_chain(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The generic route: Table 6.1's DH product (:func:`rigid.dh_frames`) -> 6-D world
        motion subspaces ``(4n, 6)`` and body inertias ``(4n, 6, 6)`` for :mod:`rigid`'s
        spatial algorithms (the plain reference for the planar fast path)."""
        q = self._q(q)
        table = dh_table(q, self.lengths)
        frames = rigid.dh_frames(
            table["sigma"],
            table["a"],
            table["alpha"],
            table["theta"],
            table["d"],
            dh_base(self.base_angle),
        )
        mass = np.zeros((self.n, JOINTS_PER_SEGMENT))
        mass[:, 1] = self.masses
        # link j's body frame is frame j (rtb/DH convention); the mass sits at its origin
        inertias = rigid.body_inertias(mass.ravel(), frames[1:, :3, 3])
        return rigid.motion_subspaces(frames, table["sigma"]), inertias

    def _project(self, mat: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """``L^T mat R`` for block-diagonal ``L``, ``R`` given compactly as ``(n, 4)``."""
        n, h = self.n, JOINTS_PER_SEGMENT
        return (mat * np.outer(left.ravel(), right.ravel())).reshape(n, h, n, h).sum(axis=(1, 3))

    def _tip_jacobian_xi(self, S: np.ndarray, tip: np.ndarray) -> np.ndarray:
        """``J_xi``: linear velocity of the tip point per joint, ``v_O + omega x p_tip``."""
        return S[:, 1:].T + np.outer([-tip[1], tip[0]], S[:, 0])

    # -- eq. 6.10 ----------------------------------------------------------------------------

    def _run_kernel(self, q, dq, *outs) -> None:
        """``_pcc_kernel.terms`` into ``outs`` (B, C, G, J, Jdot, tip; ``None`` skips one);
        input the kernel refuses is validated (fabkit's errors) and converted, then retried."""
        try:
            self._kernel(q, dq, self._consts, *outs)
        except _KERNEL_INPUT_ERRORS:
            q = np.ascontiguousarray(self._q(q))
            dq = None if dq is None else np.ascontiguousarray(self._q(dq))
            self._kernel(q, dq, self._consts, *outs)

    def B(self, q) -> np.ndarray:
        """Inertia matrix ``J_m^T B_xi J_m`` (eq. 6.10), ``(n, n)`` [kg m^2]."""
        kernel = self._kernel
        if kernel is None:
            return self._numpy_B(q)
        out = np.empty((self._n, self._n))
        try:
            kernel(q, None, self._consts, out, None, None, None, None, None)
        except _KERNEL_INPUT_ERRORS:
            self._run_kernel(q, None, out, None, None, None, None, None)
        return out

    def C(self, q, dq) -> np.ndarray:
        """Coriolis matrix ``J_m^T B_xi dJ_m + J_m^T C_xi(m(q), J_m dq) J_m`` (eq. 6.10), the
        Christoffel-consistent one (Lemma 1), ``(n, n)`` [kg m^2/s]."""
        if self._kernel is None:
            return self._numpy_C(q, dq)
        out = np.empty((self.n, self.n))
        self._run_kernel(q, dq, None, out, None, None, None, None)
        return out

    def G(self, q) -> np.ndarray:
        """Gravity torques ``J_m^T G_xi`` (eq. 6.10), ``(n,)`` [N m]."""
        kernel = self._kernel
        if kernel is None:
            return self._numpy_G(q)
        out = np.empty(self._n)
        try:
            kernel(q, None, self._consts, None, None, out, None, None, None)
        except _KERNEL_INPUT_ERRORS:
            self._run_kernel(q, None, None, None, out, None, None, None)
        return out

    def J(self, q) -> np.ndarray:
        """Tip position Jacobian ``J_xi J_m`` (eq. 6.10), ``(2, n)`` [m/rad], world axes."""
        kernel = self._kernel
        if kernel is None:
            return self._numpy_J(q)
        out = np.empty((2, self._n))
        try:
            kernel(q, None, self._consts, None, None, None, out, None, None)
        except _KERNEL_INPUT_ERRORS:
            self._run_kernel(q, None, None, None, None, out, None, None)
        return out

    def J_dot(self, q, dq) -> np.ndarray:
        """``dJ/dt`` along ``dq``, ``(2, n)`` [m/(rad s)] (analytic, for eq. 6.37)."""
        return self.terms(q, dq).J_dot

    def terms(self, q, dq=None) -> ModelTerms:
        """``B``, ``C``, ``G``, ``J`` and ``dJ/dt`` at ``(q, dq)`` from one kinematic pass
        (``C`` and ``J_dot`` are ``None`` without ``dq``); what a control step needs."""
        if self._kernel is None:
            return self.numpy_terms(q, dq)
        n = self.n
        b, g, jac, tip = np.empty((n, n)), np.empty(n), np.empty((2, n)), np.empty(2)
        if dq is None:
            self._run_kernel(q, None, b, None, g, jac, None, tip)
            return ModelTerms(b, None, g, jac, None, tip)
        c, jd = np.empty((n, n)), np.empty((2, n))
        self._run_kernel(q, dq, b, c, g, jac, jd, tip)
        return ModelTerms(b, c, g, jac, jd, tip)

    def forward_dynamics(self, q, dq, tau, f_ext=None) -> np.ndarray:
        """``ddq`` of the complete model (6.18); ``f_ext`` is a tip force ``(2,)`` [N] in world
        axes."""
        kernel = self._kernel_forward
        if kernel is None:
            return self._numpy_forward_dynamics(q, dq, tau, f_ext)
        out = np.empty(self._n)
        k, d = self.stiffness, self.damping
        try:
            kernel(q, dq, tau, f_ext, self._consts, k, d, out)
            return out
        except _KERNEL_INPUT_ERRORS:
            pass
        q, dq = np.ascontiguousarray(self._q(q)), np.ascontiguousarray(self._q(dq))
        tau = np.ascontiguousarray(np.broadcast_to(np.asarray(tau, dtype=float), (self.n,)))
        if f_ext is not None:
            f_ext = np.asarray(f_ext, dtype=float)
            if f_ext.shape != (2,):
                raise ValidationError(
                    f"f_ext has shape {f_ext.shape}: expected a planar tip force (2,)",
                    parameter="f_ext",
                )
            f_ext = np.ascontiguousarray(f_ext)
        kernel(q, dq, tau, f_ext, self._consts, k, d, out)
        return out

    # -- the numpy path ----------------------------------------------------------------------

    def _numpy_B(self, q) -> np.ndarray:
        """Inertia matrix ``J_m^T B_xi J_m`` (eq. 6.10), ``(n, n)`` [kg m^2]."""
        a, _ = self._jacobians(self._kin(self._q(q)))
        return (a.conj().T @ (self._mass_col * a)).real

    def _numpy_C(self, q, dq) -> np.ndarray:
        """Coriolis matrix ``J_m^T B_xi dJ_m + J_m^T C_xi(m(q), J_m dq) J_m`` (eq. 6.10), the
        Christoffel-consistent one (Lemma 1), ``(n, n)`` [kg m^2/s]."""
        q, dq = self._q(q), self._q(dq)
        kin = self._kin(q, second=True)
        a, w = self._jacobians(kin)
        a_dot, _ = self._jacobians_dot(kin, a, w, dq)
        return (a.conj().T @ (self._mass_col * a_dot)).real

    def _numpy_G(self, q) -> np.ndarray:
        """Gravity torques ``J_m^T G_xi`` (eq. 6.10), ``(n,)`` [N m]."""
        a, _ = self._jacobians(self._kin(self._q(q)))
        return -(self.masses @ a * self._g.conjugate()).real

    def _numpy_J(self, q) -> np.ndarray:
        """Tip position Jacobian ``J_xi J_m`` (eq. 6.10), ``(2, n)`` [m/rad], world axes."""
        _, d1, _, e, c, ends = self._kin(self._q(q))
        return _planar(1j * (ends[-1] - c) + 2.0 * d1 * e)

    def numpy_terms(self, q, dq=None) -> ModelTerms:
        """:meth:`terms` by the numpy path (what runs without the compiled kernel)."""
        q = self._q(q)
        second = dq is not None
        kin = self._kin(q, second=second)
        a, w = self._jacobians(kin)
        ah = a.conj().T
        b = (ah @ (self._mass_col * a)).real
        g = -(self.masses @ a * self._g.conjugate()).real
        tip = kin[5][-1]
        jc = 1j * tip + w
        jac = _planar(jc)
        xy = np.array([tip.real, tip.imag])
        if not second:
            return ModelTerms(b, None, g, jac, None, xy)
        dq = self._q(dq)
        a_dot, w_dot = self._jacobians_dot(kin, a, w, dq)
        jdc = 1j * (jc @ dq) + w_dot
        c = (ah @ (self._mass_col * a_dot)).real
        return ModelTerms(b, c, g, jac, _planar(jdc), xy)

    def _numpy_forward_dynamics(self, q, dq, tau, f_ext=None) -> np.ndarray:
        t = self.numpy_terms(q, dq)
        q, dq = self._q(q), self._q(dq)
        tau = np.broadcast_to(np.asarray(tau, dtype=float), (self.n,))
        rhs = tau - self.damping * dq - self.stiffness * q - t.C @ dq - t.G
        if f_ext is not None:
            f = np.asarray(f_ext, dtype=float)
            if f.shape != (2,):
                raise ValidationError(
                    f"f_ext has shape {f.shape}: expected a planar tip force (2,)",
                    parameter="f_ext",
                )
            rhs = rhs + f @ t.J
        return np.linalg.solve(t.B, rhs)

    def bias_rnea(self, q, dq) -> np.ndarray:
        """``C(q, dq) dq + G(q)`` by one planar RNEA pass over the 24-joint chain with
        ``ddxi = dJ_m dq`` (eq. 6.8), projected by ``J_m^T``: the recursive route, kept to
        check the fast path against."""
        q, dq = self._q(q), self._q(dq)
        S, rows, _, _, jm, d2 = self._chain(q)
        jmd_dq = np.zeros_like(jm)
        jmd_dq[:, 1] = jmd_dq[:, 2] = d2 * dq * dq
        bias_xi = rigid.planar_rnea(
            S, rows, (jm * dq[:, None]).ravel(), jmd_dq.ravel(), self.gravity
        )
        return (bias_xi * jm.ravel()).reshape(self.n, -1).sum(axis=1)

    def chain_terms(self, q, dq) -> ModelTerms:
        """``B``, ``C``, ``G``, ``J`` by the 24-joint recursive route (planar CRBA, the
        Echeandia-Wensing Coriolis matrix and the composite-body gravity of :mod:`rigid`)
        projected by eq. 6.10; the plain reference for the fast path (``J_dot`` is ``None``)."""
        q, dq = self._q(q), self._q(dq)
        S, rows, _, tip, jm, d2 = self._chain(q)
        jmd = np.zeros_like(jm)
        jmd[:, 1] = jmd[:, 2] = d2 * dq
        ic = rigid.composite_inertias(rows)
        bxi = rigid.planar_crba(S, ic)
        cxi = rigid.planar_coriolis(S, rows, (jm * dq[:, None]).ravel(), ic)
        c = self._project(bxi, jm, jmd) + self._project(cxi, jm, jm)
        gxi = rigid.planar_gravity(S, ic, self.gravity)
        jxi = self._tip_jacobian_xi(S, tip)
        return ModelTerms(
            self._project(bxi, jm, jm),
            c,
            (gxi * jm.ravel()).reshape(self.n, -1).sum(axis=1),
            (jxi * jm.ravel()).reshape(2, self.n, -1).sum(axis=2),
            None,
            tip,
        )

    # -- energies ----------------------------------------------------------------------------

    def mass_positions(self, q) -> np.ndarray:
        """World positions ``(n, 2)`` of the point masses (chord midpoints)."""
        return self._chain(self._q(q))[2]

    def energy(self, q, dq) -> dict[str, float]:
        """Kinetic ``1/2 dq^T B dq``, gravitational ``-sum m_i g . p_i`` and elastic
        ``1/2 sum k_i q_i^2`` energies [J] and their total."""
        q, dq = self._q(q), self._q(dq)
        kinetic = 0.5 * dq @ self.B(q) @ dq
        potential = -float(self.masses @ (self.mass_positions(q) @ self.gravity))
        elastic = 0.5 * float(self.stiffness @ (q * q))
        return {
            "kinetic": float(kinetic),
            "gravitational": potential,
            "elastic": elastic,
            "total": float(kinetic) + potential + elastic,
        }


# -- plain reference implementation (tests check the fast path against it) -------------------


def _midpoint_jacobians(model: AugmentedModel, q) -> np.ndarray:
    """``(n, 2, n)`` Jacobians of the chord midpoints, from the PCC segment-end Jacobians."""
    q = np.asarray(q, dtype=float)
    n = model.n
    ends = np.zeros((n + 1, 2, n))
    for i in range(1, n + 1):
        ends[i, :, :i] = tip_jacobian(q[:i], model.lengths[:i], model.base_angle)[:2]
    return 0.5 * (ends[:-1] + ends[1:])


def reference_inertia(model: AugmentedModel, q) -> np.ndarray:
    """Lagrangian ``B = sum_i m_i J_pi^T J_pi`` of point masses at the chord midpoints."""
    jp = _midpoint_jacobians(model, q)
    return np.einsum("i,iak,ial->kl", model.masses, jp, jp)


def reference_gravity(model: AugmentedModel, q) -> np.ndarray:
    """``G = dV/dq = -sum_i m_i J_pi^T g`` for the same point masses."""
    jp = _midpoint_jacobians(model, q)
    return -np.einsum("i,iak,a->k", model.masses, jp, model.gravity)


def reference_mass_positions(model: AugmentedModel, q) -> np.ndarray:
    """Chord midpoints from :func:`pcc.forward_kinematics` (``(n, 2)``)."""
    fk = forward_kinematics(np.asarray(q, dtype=float), model.lengths, model.base_angle)
    return 0.5 * (fk[:-1, :2] + fk[1:, :2])
