"""Quasi-static plant of a pneumatically driven planar arm (thesis 3.5, 3.6.9, 5.3.2, 7.1.3).

Each bidirectional segment is driven by two sealed pneumatic cylinders (agonist and
antagonist), each closed at atmospheric pressure with its piston fully retracted (position 0).
Per side, from the piston position ``s`` [m]:

1. **Air compression** (isothermal ideal gas, the physics of
   :class:`fabkit.analysis.characterize.Supply`, whose dead volume and ambient pressure the plant
   reuses): the air in cylinder + line + chamber keeps ``p_atm (V_d + V_0)`` and now fills
   ``V_d - A s + V_ch(q)``, so the gauge pressure is
   ``p = p_atm (V_d + V_0) / (V_d - A s + V_ch) - p_atm``, the closed-form inverse of
   :func:`fabkit.analysis.characterize.supplied_volume` (the tests check the round trip).
2. **Chamber volume**: ``V_ch = V_0 s(p) + G(p) q`` on the agonist and ``V_0 s(p) - G(p) q``
   on the antagonist: the wall ballooning ``s(p)`` (the thick-walled tube) and the bending
   part ``dV = G dtheta`` (virtual work) of :mod:`fabkit.analysis.bending`. The pressure then
   appears on both sides of the gas law; it is solved per chamber by bisection (the residual is
   monotone in ``p``).
3. **Curvature** (the moment law of :mod:`fabkit.analysis.bending`, chosen over the tabulated
   characterization because it handles two opposed pressures): the net follower moment
   ``M = G_a(p_a) p_a - G_b(p_b) p_b`` bends the segment to ``q_s = M L / EI(p_a, p_b)``, with
   the gains ``G(p)`` of the ballooned lumen and ``EI`` stiffened by both rings
   (``EI_0 + dEI(p_a) + dEI(p_b)``). A :class:`SegmentModel` without lumen tables (given by
   hand) keeps the rest values ``G = G_0``, ``s = 1``, ``EI = EI_0``; pressures beyond the end
   of a table (the segment's material limit) hold its last row and are flagged in
   :attr:`PlantState.beyond_limit`.
4. **First-order lag** ``dq/dt = (q_s - q) / tau`` (exact discretisation), with ``tau`` the
   Kelvin-Voigt retardation time ``d / k`` of :mod:`fabkit.analysis.impedance` (thesis 7.2.2.2,
   about 0.2 s): the segment's viscous creep toward its static shape; the pressure equalisation
   in the line is taken as instantaneous (quasi-static).
5. **Stick-slip at the rollers** (optional, the failure cause of 7.1.3; off while the static
   friction is 0): a Coulomb band on the curvature rate. A stuck segment stays put until the
   unbalanced moment ``(EI / L)(q_s - q)`` exceeds the static friction moment; it then slips
   toward ``q_s`` offset by the kinetic friction moment and sticks again once the unbalanced
   moment falls within the kinetic band. It is deterministic (no random numbers).

Shapes: piston positions are ``(n, 2)`` arrays ``[agonist, antagonist]`` in metres within
``[0, stroke_m]``; ``q`` is ``(n,)`` in radians (degree of curvature, :mod:`fabkit.control.pcc`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fabkit.analysis.characterize import CYLINDER_BORE_M, Supply
from fabkit.analysis.impedance import DAMPING_TIME_S
from fabkit.errors import ValidationError
from fabkit.params import Params, param

if TYPE_CHECKING:
    from fabkit.actuators.base import Actuator

__all__ = [
    "LumenTable",
    "PlantState",
    "QuasiStaticArmPlant",
    "QuasiStaticParams",
    "SegmentModel",
]

#: Piston positions may leave [0, stroke] by this much (m) before they are rejected (float noise
#: of the controller's clipping).
STROKE_TOL_M = 1e-9
#: Fixed-point tolerance (rad) of :meth:`QuasiStaticArmPlant.equilibrium`; the map contracts by
#: ``G^2 L p_abs / (EI V_gas)``, ~4e-3 for the default ribbed segment, so few iterations suffice.
EQUILIBRIUM_TOL_RAD = 1e-12
EQUILIBRIUM_MAX_ITER = 100


#: Pressure solve per chamber: residual tolerance [Pa] and iteration cap (Illinois converges
#: in ~10 iterations from the [vacuum, empty-chamber] bracket).
PRESSURE_TOL_PA = 1e-6
PRESSURE_ITERATIONS = 100
#: Samples per chamber of the resampled lumen tables (uniform in pressure up to the limit);
#: against the 400-step analysis grid the interpolated moment differs by < 1e-4 (tested).
LUMEN_SAMPLES = 513


@dataclass(frozen=True, eq=False)
class LumenTable:
    """The pressure-dependent lumen of one side (:func:`fabkit.analysis.bending.bending_curve`
    up to its material limit): gain ``G(p) = M / p``, wall-ballooning areal stretch ``s(p)``
    and series bending stiffness ``EI(p)`` on a rising gauge-pressure grid (SI)."""

    pressure_pa: np.ndarray
    gain_Nm_per_Pa: np.ndarray
    areal_stretch: np.ndarray
    EI_Nm2: np.ndarray

    @classmethod
    def from_curve(cls, curve) -> LumenTable:
        p = np.asarray(curve.pressure_pa, float)
        gain = np.empty_like(p)
        gain[1:] = curve.moment_Nm[1:] / p[1:]
        gain[0] = curve.model.gain_Nm_per_Pa
        return cls(p, gain, np.asarray(curve.areal_stretch), np.asarray(curve.EI_Nm2))

    @property
    def limit_pa(self) -> float:
        return float(self.pressure_pa[-1])

    def at(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G``, ``s`` and ``EI`` at gauge pressures ``p`` (held beyond the table's ends)."""
        g = np.interp(p, self.pressure_pa, self.gain_Nm_per_Pa)
        st = np.interp(p, self.pressure_pa, self.areal_stretch)
        ei = np.interp(p, self.pressure_pa, self.EI_Nm2)
        return g, st, ei


@dataclass(frozen=True)
class SegmentModel:
    """One bidirectional segment in SI: length, bending stiffness of the actuation law (for a
    generated segment ``L EI_c / L_c``: the chamber moment bends its span only, see
    :mod:`fabkit.analysis.bending`), actuation gains ``G = dM/dp`` and chamber volumes per side,
    and where the numbers came from."""

    length_m: float
    EI_Nm2: float
    gain_agonist_Nm_per_Pa: float
    gain_antagonist_Nm_per_Pa: float
    volume_agonist_m3: float
    volume_antagonist_m3: float
    source: str = "given"
    lumen: tuple[LumenTable, LumenTable] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name in ("length_m", "EI_Nm2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValidationError(
                    f"segment.{name} = {v!r}: must be finite and > 0",
                    parameter=f"segment.{name}",
                    value=v,
                )
        for name in (
            "gain_agonist_Nm_per_Pa",
            "gain_antagonist_Nm_per_Pa",
            "volume_agonist_m3",
            "volume_antagonist_m3",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValidationError(
                    f"segment.{name} = {v!r}: must be finite and >= 0",
                    parameter=f"segment.{name}",
                    value=v,
                )

    @property
    def stiffness_Nm_per_rad(self) -> float:
        """Rotational stiffness ``EI / L`` of the degree of curvature."""
        return self.EI_Nm2 / self.length_m

    @classmethod
    def from_actuator(cls, actuator: Actuator, *, lumen: bool = True) -> SegmentModel:
        """Both sides of a generated bidirectional segment through
        :func:`fabkit.analysis.bending.chamber_model` (sections sliced from its solids) and,
        with ``lumen``, their pressure-dependent lumen tables up to the material limit."""
        from fabkit.analysis.bending import bending_curve, chamber_model

        sides = {c.side for c in actuator.chambers}
        if not {"agonist", "antagonist"} <= sides:
            raise ValidationError(
                f"{actuator.morphology}: the quasi-static plant needs a bidirectional segment "
                f"(agonist and antagonist chambers); this one has {', '.join(sorted(sides))}",
                parameter="actuator",
                value=actuator.morphology,
            )
        a, b = chamber_model(actuator, "agonist"), chamber_model(actuator, "antagonist")
        tables = None
        if lumen:
            # up to the material limit only (no angle cap: the plant's curvature is signed)
            curves = [bending_curve(m, 1e7, max_angle_rad=math.inf) for m in (a, b)]
            tables = (LumenTable.from_curve(curves[0]), LumenTable.from_curve(curves[1]))
        return cls(
            length_m=a.length_m,
            EI_Nm2=a.actuation_EI_Nm2,  # the moment bends the chamber span (analysis.bending)
            gain_agonist_Nm_per_Pa=a.gain_Nm_per_Pa,
            gain_antagonist_Nm_per_Pa=b.gain_Nm_per_Pa,
            volume_agonist_m3=a.chamber_volume_m3,
            volume_antagonist_m3=b.chamber_volume_m3,
            source=f"analysis.bending.chamber_model({actuator.morphology})",
            lumen=tables,
        )


@dataclass(frozen=True)
class QuasiStaticParams(Params):
    """Lag, cylinder bore and roller friction of :class:`QuasiStaticArmPlant`."""

    prefix = "plant"

    time_constant_s: float = param(
        DAMPING_TIME_S,
        "s",
        lo=1e-4,
        hi=100.0,
        doc="first-order lag of the curvature; default d/k of thesis 7.2.2.2 (analysis.impedance)",
    )
    bore_m: float = param(
        CYLINDER_BORE_M,
        "m",
        lo=1e-3,
        hi=0.5,
        doc="cylinder bore; default the 2-1/2 in Bimba cylinder (thesis 3.6.2.2, fn. 25)",
    )
    static_friction_Nm: float = param(
        0.0, "N m", lo=0.0, hi=10.0, doc="roller stick-slip breakaway moment; 0 = off"
    )
    kinetic_friction_Nm: float = param(
        0.0, "N m", lo=0.0, hi=10.0, doc="roller sliding friction moment (<= static)"
    )

    def rules(self):
        if self.kinetic_friction_Nm > self.static_friction_Nm:
            yield self.fail(
                "kinetic_friction_Nm",
                f"must not exceed static_friction_Nm = {self.static_friction_Nm:g} N m",
            )

    @property
    def bore_area_m2(self) -> float:
        return math.pi * self.bore_m**2 / 4.0


@dataclass(frozen=True)
class PlantState:
    """Snapshot: time [s], curvature ``q`` (n,), gauge pressures (n, 2) [Pa], piston
    positions (n, 2) [m], which segments are stuck (n,) and which chambers are past the end of
    their lumen table, the material limit (n, 2)."""

    t: float
    q: np.ndarray
    pressure_pa: np.ndarray
    pistons_m: np.ndarray
    stuck: np.ndarray
    beyond_limit: np.ndarray | None = None


class QuasiStaticArmPlant:
    """Piston positions -> curvature for ``n`` segments (module docstring for the model)."""

    def __init__(
        self,
        segments: Sequence[SegmentModel],
        params: QuasiStaticParams | None = None,
        supply: Supply | None = None,
        q0: Sequence[float] | None = None,
    ) -> None:
        if len(segments) == 0:
            raise ValidationError("segments: need at least one segment", parameter="segments")
        self.segments = tuple(segments)
        self.params = params if params is not None else QuasiStaticParams()
        self.supply = supply if supply is not None else Supply()
        seg = self.segments
        self._length = np.array([s.length_m for s in seg])
        self._k = np.array([s.stiffness_Nm_per_rad for s in seg])
        self._gain = np.array(
            [[s.gain_agonist_Nm_per_Pa, s.gain_antagonist_Nm_per_Pa] for s in seg]
        )
        self._v0 = np.array([[s.volume_agonist_m3, s.volume_antagonist_m3] for s in seg])
        self._ei0 = self._k * self._length
        self._tables = [s.lumen for s in seg]
        self._nonlinear = any(t is not None for t in self._tables)
        self._stack_tables()
        self.reset(q0)

    # ---- geometry of the supply -------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.segments)

    @property
    def stroke_m(self) -> float:
        """Piston travel that sweeps the supply's stroke volume."""
        return self.supply.stroke_volume_m3 / self.params.bore_area_m2

    # ---- the static model --------------------------------------------------------------
    def _check_pistons(self, pistons) -> np.ndarray:
        x = np.asarray(pistons, dtype=float)
        if x.shape != (self.n, 2) or not np.all(np.isfinite(x)):
            raise ValidationError(
                f"piston_positions: expected a finite ({self.n}, 2) array [agonist, antagonist] "
                f"in m, got shape {x.shape}",
                parameter="piston_positions",
            )
        lo, hi = -STROKE_TOL_M, self.stroke_m + STROKE_TOL_M
        if np.any(x < lo) or np.any(x > hi):
            bad = float(x[(x < lo) | (x > hi)][0])
            raise ValidationError(
                f"piston_positions: {bad:.6g} m is outside the stroke 0..{self.stroke_m:.6g} m",
                parameter="piston_positions",
                value=bad,
            )
        return np.clip(x, 0.0, self.stroke_m)

    def _stack_tables(self) -> None:
        """Resample every chamber's lumen table onto ``LUMEN_SAMPLES`` points of its own
        uniform grid ``[0, limit]`` so that :meth:`_lumen` interpolates all chambers at once."""
        n = self.n
        u = np.linspace(0.0, 1.0, LUMEN_SAMPLES)
        self._limit = np.full((n, 2), np.inf)
        # one (3, 2n * samples) table (gain, areal stretch, EI change) for a single gather
        tabs = np.empty((3, n, 2, LUMEN_SAMPLES))
        tabs[0] = self._gain[:, :, None]
        tabs[1], tabs[2] = 1.0, 0.0
        for i, tables in enumerate(self._tables):
            for j, table in enumerate(tables or ()):
                g, st, ei = table.at(u * table.limit_pa)
                self._limit[i, j] = table.limit_pa
                tabs[:, i, j] = g, st, ei - table.EI_Nm2[0]
        self._tabs = tabs.reshape(3, -1)
        self._rows = np.arange(2 * n) * LUMEN_SAMPLES

    def _lumen(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gains ``G`` (n, 2), areal stretches ``s`` (n, 2) and ``EI`` (n,) at pressures ``p``
        (module docstring, steps 2-3); rest values for segments without lumen tables."""
        with np.errstate(invalid="ignore"):
            u = np.clip(np.where(np.isinf(self._limit), 0.0, p / self._limit), 0.0, 1.0)
        x = (u * (LUMEN_SAMPLES - 1)).ravel()
        k = np.minimum(x.astype(int), LUMEN_SAMPLES - 2)
        w = x - k
        flat = self._rows + k
        lo, hi = self._tabs[:, flat], self._tabs[:, flat + 1]
        g, st, dei = (lo + w * (hi - lo)).reshape((3, *p.shape))
        return g, st, self._ei0 + dei.sum(axis=1)

    def pressures(self, pistons, q=None) -> np.ndarray:
        """Gauge pressures ``(n, 2)`` [Pa] at piston positions and curvature ``q`` (default the
        current state): isothermal compression of the sealed air (module docstring, step 1-2)."""
        x = self._check_pistons(pistons)
        qq = self.q if q is None else np.asarray(q, dtype=float)
        sign = np.array([1.0, -1.0])
        vd, patm = self.supply.dead_volume_m3, self.supply.p_atm_pa
        held = vd - self.params.bore_area_m2 * x
        if not self._nonlinear:
            chamber = np.maximum(self._v0 + sign * self._gain * qq[:, None], 0.0)
            return patm * (vd + self._v0) / (held + chamber) - patm
        # root of r(p) = p - gas_law(p), increasing in p, by the Illinois variant of regula
        # falsi (superlinear, never leaves its bracket): from a vacuum to an empty chamber
        v0 = vd + self._v0

        def residual(pp: np.ndarray) -> np.ndarray:
            gain, stretch, _ = self._lumen(pp)
            chamber = np.maximum(self._v0 * stretch + sign * gain * qq[:, None], 0.0)
            return pp - (patm * v0 / (held + chamber) - patm)

        a = np.full(x.shape, -patm * (1.0 - 1e-12))
        b = patm * v0 / held - patm
        fa, fb = residual(a), residual(b)
        side = np.zeros(x.shape)
        for _ in range(PRESSURE_ITERATIONS):
            c = (a * fb - b * fa) / (fb - fa)
            fc = residual(c)
            if np.max(np.abs(fc)) < PRESSURE_TOL_PA:
                return c
            left = np.sign(fc) == np.sign(fa)
            # replace the endpoint on the same side as c; halve the stale one's value (Illinois)
            a, fa = np.where(left, c, a), np.where(left, fc, fa)
            b, fb = np.where(left, b, c), np.where(left, fb, fc)
            fb = np.where(left & (side > 0), fb / 2, fb)
            fa = np.where(~left & (side < 0), fa / 2, fa)
            side = np.where(left, 1.0, -1.0)
        return c

    def _curvature_at(self, p: np.ndarray) -> np.ndarray:
        """``q_s = (G_a p_a - G_b p_b) L / EI`` (step 3)."""
        gain, _, ei = self._lumen(p) if self._nonlinear else (self._gain, None, self._ei0)
        moment = gain[:, 0] * p[:, 0] - gain[:, 1] * p[:, 1]
        return moment * self._length / ei

    def static_curvature(self, pistons, q=None) -> np.ndarray:
        """The static curvature at the pressures of :meth:`pressures` (step 3)."""
        return self._curvature_at(self.pressures(pistons, q))

    def beyond_limit(self, p: np.ndarray) -> np.ndarray:
        """Chambers ``(n, 2)`` whose pressure is past the end of their lumen table."""
        return np.asarray(p) > self._limit

    def equilibrium(self, pistons) -> np.ndarray:
        """The self-consistent static curvature (fixed point of :meth:`static_curvature`)."""
        q = np.zeros(self.n)
        for _ in range(EQUILIBRIUM_MAX_ITER):
            nxt = self.static_curvature(pistons, q)
            if np.max(np.abs(nxt - q)) < EQUILIBRIUM_TOL_RAD:
                return nxt
            q = nxt
        return q

    # ---- dynamics ------------------------------------------------------------------------
    def reset(self, q0: Sequence[float] | None = None) -> None:
        self.q = np.zeros(self.n) if q0 is None else np.array(q0, dtype=float).reshape(self.n)
        self.t = 0.0
        self.stuck = np.ones(self.n, dtype=bool)
        self._pistons = np.zeros((self.n, 2))
        self._pressure = np.zeros((self.n, 2))

    def step(self, piston_positions, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] with the pistons held at ``piston_positions``; returns ``q``."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValidationError(f"dt = {dt!r}: must be finite and > 0", parameter="dt", value=dt)
        x = self._check_pistons(piston_positions)
        p = self.pressures(x)
        q_s = self._curvature_at(p)
        alpha = 1.0 - math.exp(-dt / self.params.time_constant_s)
        if self.params.static_friction_Nm > 0.0:
            self.q = self._stick_slip(q_s, alpha)
        else:
            self.q = self.q + alpha * (q_s - self.q)
        self.t += dt
        self._pistons = x
        self._pressure = p
        return self.q.copy()

    def _stick_slip(self, q_s: np.ndarray, alpha: float) -> np.ndarray:
        """Coulomb band on the curvature rate (module docstring, step 5)."""
        unbalanced = self._k * (q_s - self.q)
        ms, mk = self.params.static_friction_Nm, self.params.kinetic_friction_Nm
        breakaway = self.stuck & (np.abs(unbalanced) > ms)
        resting = ~self.stuck & (np.abs(unbalanced) <= mk)
        self.stuck = (self.stuck & ~breakaway) | resting
        sliding = ~self.stuck
        target = q_s - np.sign(unbalanced) * mk / self._k
        moved = self.q + alpha * (target - self.q)
        return np.where(sliding, moved, self.q)

    @property
    def state(self) -> PlantState:
        return PlantState(
            self.t,
            self.q.copy(),
            self._pressure.copy(),
            self._pistons.copy(),
            self.stuck.copy(),
            self.beyond_limit(self._pressure),
        )
