"""Large-deflection beam model of a bending segment in Exudyn (thesis 3.2.2.4, Fig. 3-6/3-7).

The segment is a planar geometrically exact (Simo-Reissner) beam, clamped at the base
(``ObjectBeamGeometricallyExact2D`` on ``NodeRigidBody2D`` nodes). Exudyn's x is the actuator
axis and its +y the actuator's bending direction, so a positive angle bends toward the side the
agonist drives the tip. Element stiffness and mass come from :mod:`fabkit.analysis.sections`.

Pressure law (stated, not identified): the pressure on a side's chamber end walls (area
``A_end``) acts at the lever arm ``e`` from the chamber centroid to the effective neutral axis,
giving a bending moment ``M(p) = p A_end e`` (``SectionProperties.actuation_gain_Nm_per_Pa``).
Assumptions: the walls carry the pressure force without loss to radial ballooning (so the law
over-predicts where the chamber balloons, e.g. the cylindrical segment, thesis 3.2.2.4); the
gain is constant (linear in p, thesis 6.2.3 / Fig. 7-12); the moment is a follower load (it
turns with the cross-section, automatic for a planar moment).

The moment acts over the chamber span (``BeamModel.moment_elements``, from the sections: from
the first to the last station a chamber is in, with a node at each end), as a couple of follower
torques at the span's two ends; beyond the span the body is unloaded
(:mod:`fabkit.analysis.bending`). A
``BeamModel`` without a span (``uniform``) takes the moment at the tip, uniform along the beam.
Inside the span the moment is uniform: it gives the constant curvature the thesis measures
(3.2.2.4) and models (PCC, 6.2); a station-wise moment ``p A_c(x) e(x)`` would be zero between
closed chambers (their pressure forces self-equilibrate) and cannot represent the ballooning of
pleats and ribs that really bends these segments.

Blocking force (Fig. 3-6, bottom row): a plate normal to the bending direction touches the tip;
the tip's displacement along the bending direction is constrained to zero (it may slide along
the plate and rotate) and the plate's reaction is reported.
"""

from __future__ import annotations

import logging
import math
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fabkit.analysis.impedance import DAMPING_TIME_S
from fabkit.errors import SolverError, ValidationError
from fabkit.params import Params, finite_number, param, whole_number

if TYPE_CHECKING:
    from fabkit.analysis.sections import SectionProperties

log = logging.getLogger(__name__)

#: Shear modulus over Young's modulus for an incompressible elastomer (nu = 0.5: G = E / 3),
#: applied to every material; the thin acetal film (nu ~ 0.35) differs by under 10 %.
SHEAR_MODULUS_RATIO = 1.0 / 3.0
#: Timoshenko shear correction factor of a rectangular section (Cowper 1966: 5/6).
SHEAR_CORRECTION = 5.0 / 6.0

#: EA L^2 / EI and GA L^2 / EI of a "rigid" axis: axial and shear compliance then change the
#: tip deflection by ~1e-4 relative; 1e6 makes Exudyn's Newton residual ill-conditioned at tiny
#: loads (measured: it fails for M L / EI = 1e-5 at 1e6, converges at 1e4).
RIGID_FACTOR = 1e4


@dataclass(frozen=True)
class FemSettings(Params):
    """Discretisation and loading of the beam model."""

    prefix = "fem"

    elements: int = param(16, lo=1, hi=400, kind=int, doc="beam elements along the segment")
    load_steps: int = param(8, lo=1, hi=1000, kind=int, doc="static load steps per solve")
    damping_time_s: float = param(
        DAMPING_TIME_S,
        "s",
        lo=0.0,
        hi=100.0,
        doc="Kelvin-Voigt time (damping = time x stiffness); thesis 7.2.2.2 d/k",
    )
    gravity_axial: float = param(0.0, "m/s^2", lo=-100.0, hi=100.0, doc="gravity along +x")
    gravity_bending: float = param(
        0.0, "m/s^2", lo=-100.0, hi=100.0, doc="gravity along the bending direction"
    )
    payload_kg: float = param(0.0, "kg", lo=0.0, hi=100.0, doc="point mass at the tip")


@dataclass(frozen=True, eq=False)
class BeamModel:
    """Element-wise beam properties (SI, arrays of shape ``(elements,)``)."""

    length_m: float
    EI_Nm2: np.ndarray
    EA_N: np.ndarray
    GA_N: np.ndarray
    mass_per_length_kg_m: np.ndarray
    rotary_inertia_kg_m: np.ndarray
    actuation_gain_Nm_per_Pa: float
    source: str = "uniform"
    #: Element range ``(first, stop)`` the pressure moment acts over (the chamber span);
    #: ``None``: the whole beam (a tip moment).
    moment_elements: tuple[int, int] | None = None
    #: Node positions along the beam, ``0`` to ``length_m`` (``elements + 1``, increasing);
    #: ``None``: equal elements. :meth:`from_sections` puts nodes at the chamber span's ends.
    node_x_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        _check_length(self.length_m)
        n = np.asarray(self.EI_Nm2).size
        if n < 1:
            raise ValidationError("beam: needs at least one element", parameter="elements")
        for name, positive in (
            ("EI_Nm2", True),
            ("EA_N", True),
            ("GA_N", True),
            ("mass_per_length_kg_m", False),
            ("rotary_inertia_kg_m", False),
        ):
            values = np.asarray(getattr(self, name), float)
            if values.shape != (n,):
                raise ValidationError(
                    f"beam.{name} has shape {values.shape}: expected ({n},), one per element",
                    parameter=name,
                )
            if not np.all(np.isfinite(values)) or np.any(values <= 0 if positive else values < 0):
                rule = "positive" if positive else "non-negative"
                raise ValidationError(
                    f"beam.{name}: every element needs a {rule} finite value", parameter=name
                )
            object.__setattr__(self, name, values)
        if self.node_x_m is not None:
            x = np.asarray(self.node_x_m, float)
            if (
                x.shape != (n + 1,)
                or not np.all(np.diff(x) > 0)
                or abs(x[0]) > 1e-12
                or abs(x[-1] - self.length_m) > 1e-9 * self.length_m
            ):
                raise ValidationError(
                    f"beam.node_x_m: need {n + 1} increasing positions from 0 to length_m",
                    parameter="node_x_m",
                )
            object.__setattr__(self, "node_x_m", x)
        if self.moment_elements is not None:
            first, stop = self.moment_elements
            if not 0 <= first < stop <= n:
                raise ValidationError(
                    f"beam.moment_elements = {self.moment_elements}: need 0 <= first < stop <= {n}",
                    parameter="moment_elements",
                )

    @property
    def elements(self) -> int:
        return int(self.EI_Nm2.size)

    @property
    def element_lengths_m(self) -> np.ndarray:
        """Length of each element (m)."""
        if self.node_x_m is None:
            return np.full(self.elements, self.length_m / self.elements)
        return np.diff(self.node_x_m)

    @property
    def bending_stiffness_Nm2(self) -> float:
        """Series bending stiffness ``L / sum(l_e / EI_e)`` (uniform-moment equivalent)."""
        return float(self.length_m / np.sum(self.element_lengths_m / self.EI_Nm2))

    @property
    def moment_compliance_rad_per_Nm(self) -> float:
        """Small-deflection tip angle per unit pressure moment: ``sum(l_e / EI_e)`` over the
        elements the moment acts on (the whole beam for a tip moment: ``L / EI``)."""
        first, stop = (0, self.elements) if self.moment_elements is None else self.moment_elements
        le = self.element_lengths_m
        return float(np.sum(le[first:stop] / self.EI_Nm2[first:stop]))

    @classmethod
    def uniform(
        cls,
        length_m: float,
        EI_Nm2: float,
        *,
        elements: int,
        EA_N: float | None = None,
        GA_N: float | None = None,
        mass_per_length_kg_m: float = 0.0,
        rotary_inertia_kg_m: float = 0.0,
        actuation_gain_Nm_per_Pa: float = 0.0,
    ) -> BeamModel:
        """A prismatic beam; EA and GA default to :data:`RIGID_FACTOR` EI / L^2 (practically
        inextensible and shear-rigid: Euler-Bernoulli)."""
        _check_length(length_m)
        if isinstance(elements, bool) or not isinstance(elements, int | np.integer):
            raise ValidationError(
                f"elements = {elements!r}: must be a whole number", parameter="elements"
            )
        if elements < 1:
            raise ValidationError(
                f"elements = {elements}: must be at least 1", parameter="elements", value=elements
            )
        if np.ndim(EI_Nm2) != 0:
            raise ValidationError(
                "EI_Nm2: a uniform beam takes one value (build BeamModel itself for one per "
                "element)",
                parameter="EI_Nm2",
            )
        rigid = RIGID_FACTOR * EI_Nm2 / length_m**2
        ones = np.ones(int(elements))
        return cls(
            length_m=float(length_m),
            EI_Nm2=EI_Nm2 * ones,
            EA_N=(rigid if EA_N is None else EA_N) * ones,
            GA_N=(rigid if GA_N is None else GA_N) * ones,
            mass_per_length_kg_m=mass_per_length_kg_m * ones,
            rotary_inertia_kg_m=rotary_inertia_kg_m * ones,
            actuation_gain_Nm_per_Pa=float(actuation_gain_Nm_per_Pa),
        )

    @classmethod
    def from_sections(
        cls, sections: SectionProperties, elements: int, side: str = "agonist"
    ) -> BeamModel:
        """Average the stations inside each element: compliances in series (harmonic mean) for
        EI, EA and GA, arithmetic mean for mass; rotary inertia as a rectangle of the section's
        depth, ``mu (2 Delta)^2 / 12``; shear ``GA = 5/6 E/3 A`` summed over materials.

        Element ends fall on station bin edges, with a node at each end of the chamber span
        (the pressure couple acts there, over exactly the span ``L_c`` of
        :mod:`fabkit.analysis.bending`): the elements are shared among the stretches before,
        in and after the span by their lengths, at least one each. Rounding the span out to
        whole equal elements gave the default ribbed segment 37.8 mm of span for 34.5 mm
        (9 % more angle) and made a sweep's angle move in steps."""
        n = sections.x_m.size
        if elements > n:
            raise ValidationError(
                f"fem.elements = {elements}: more elements than the {n} section stations",
                parameter="fem.elements",
                value=elements,
            )
        inside = np.nonzero(sections.chamber_span(side))[0] if side in sections.sides else []
        cuts = sorted({int(inside[0]), int(inside[-1]) + 1} - {0, n}) if len(inside) else []
        edges = _element_edges(n, elements, cuts)
        elements = edges.size - 1
        owner = np.searchsorted(edges, np.arange(n), side="right") - 1

        def harmonic(values: np.ndarray) -> np.ndarray:
            return np.bincount(owner, minlength=elements) / np.bincount(owner, 1.0 / values)

        def mean(values: np.ndarray) -> np.ndarray:
            return np.bincount(owner, values) / np.bincount(owner, minlength=elements)

        ga = SHEAR_CORRECTION * SHEAR_MODULUS_RATIO * sections.EA_N
        mu = mean(sections.mass_per_length_kg_m)
        # the chamber span (analysis.bending): its first and last stations' elements, whose
        # outer ends are the span's ends
        span = (int(owner[inside[0]]), int(owner[inside[-1]]) + 1) if len(inside) else None
        depth = mean(2.0 * sections.half_depth_m)
        return cls(
            length_m=sections.length_m,
            EI_Nm2=harmonic(sections.EI_Nm2),
            EA_N=harmonic(sections.EA_N),
            GA_N=harmonic(ga),
            mass_per_length_kg_m=mu,
            rotary_inertia_kg_m=mu * depth**2 / 12.0,
            actuation_gain_Nm_per_Pa=sections.actuation_gain_Nm_per_Pa(side),
            source=f"sections of {sections.morphology} ({side})",
            moment_elements=span,
            node_x_m=edges * (sections.length_m / n),
        )


def _element_edges(stations: int, elements: int, cuts: list[int]) -> np.ndarray:
    """Element ends as station-bin indices ``0 .. stations``: every index in ``cuts`` is one,
    and the ``elements`` are shared among the stretches between cuts in proportion to their
    length (largest remainder), at least one each and at most one per bin."""
    bounds = [0, *cuts, stations]
    sizes = np.diff(bounds)
    want = max(elements, sizes.size)
    share = sizes * want / stations
    count = np.clip(np.floor(share).astype(int), 1, sizes)
    for k in np.argsort(-(share - np.floor(share))):
        if count.sum() >= want:
            break
        if count[k] < sizes[k]:
            count[k] += 1
    while count.sum() > want:  # the at-least-one floor overshot: take from the largest share
        k = int(np.argmax(np.where(count > 1, count / share, -np.inf)))
        count[k] -= 1
    edges = [
        np.round(np.linspace(a, b, c + 1)).astype(int)[:-1]
        for a, b, c in zip(bounds[:-1], bounds[1:], count, strict=True)
    ]
    return np.concatenate([*edges, [stations]])


@dataclass(frozen=True, eq=False)
class FemResult:
    """Static bend (and optionally blocking) results per pressure."""

    bending_stiffness_Nm2: float
    length_m: float
    actuation_gain_Nm_per_Pa: float
    pressure_pa: np.ndarray
    moment_Nm: np.ndarray
    angle_rad: np.ndarray
    tip_position_m: np.ndarray
    blocking_force_N: np.ndarray | None
    settings: FemSettings
    source: str
    #: with blocking: the tip's rotation and position against the plate (``angle_rad`` and
    #: ``tip_position_m`` are always the free bend's)
    blocked_angle_rad: np.ndarray | None = None
    blocked_tip_position_m: np.ndarray | None = None
    #: ``sum(l_e / EI_e)`` over the span the moment acts on (:class:`BeamModel`).
    moment_compliance_rad_per_Nm: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def linear_angle_rad(self) -> np.ndarray:
        """Small-deflection reference ``M sum(l_e / EI_e)`` over the moment's span (``M L /
        EI`` for a tip moment; ignores gravity and payload)."""
        return self.moment_Nm * self.moment_compliance_rad_per_Nm

    def to_dict(self) -> dict[str, Any]:
        out = {
            "bending_stiffness_Nm2": self.bending_stiffness_Nm2,
            "length_m": self.length_m,
            "actuation_gain_Nm_per_Pa": self.actuation_gain_Nm_per_Pa,
            "source": self.source,
            "settings": self.settings.to_dict(),
            "points": [],
        }
        for i, p in enumerate(self.pressure_pa):
            row = {
                "pressure_pa": float(p),
                "moment_Nm": float(self.moment_Nm[i]),
                "angle_rad": float(self.angle_rad[i]),
                "linear_angle_rad": float(self.linear_angle_rad[i]),
                "tip_position_m": self.tip_position_m[i].tolist(),
            }
            if self.blocking_force_N is not None:
                row["blocking_force_N"] = float(self.blocking_force_N[i])
            if self.blocked_angle_rad is not None:
                row["blocked_angle_rad"] = float(self.blocked_angle_rad[i])
                row["blocked_tip_position_m"] = self.blocked_tip_position_m[i].tolist()
            out["points"].append(row)
        return out


@dataclass(frozen=True, eq=False)
class StepResponse:
    """Tip angle after a pressure (moment) step at t = 0, from rest."""

    time_s: np.ndarray
    angle_rad: np.ndarray
    static_angle_rad: float
    moment_Nm: float

    @property
    def overshoot(self) -> float:
        """Peak beyond the static angle, as a fraction of it, on the side the angle settles
        to (0 for an unloaded beam, which stays at rest)."""
        if self.static_angle_rad == 0.0:
            return 0.0
        side = math.copysign(1.0, self.static_angle_rad)
        return float(np.max(side * self.angle_rad) / abs(self.static_angle_rad) - 1.0)


# ---- model assembly ---------------------------------------------------------------------


class _Model:
    """One Exudyn system: clamped beam, tip moment, optional plate, gravity and payload."""

    def __init__(self, beam: BeamModel, settings: FemSettings, moment: float, blocking: bool):
        import exudyn as exu
        from exudyn import itemInterface as ei

        self.exu = exu
        self.sc = exu.SystemContainer()
        mbs = self.mbs = self.sc.AddSystem()
        n, le = beam.elements, beam.element_lengths_m
        x = np.concatenate([[0.0], np.cumsum(le)])
        tau = settings.damping_time_s
        ground = mbs.AddNode(ei.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
        self.nodes = [
            mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[float(x[i]), 0.0, 0.0]))
            for i in range(n + 1)
        ]
        self.bodies = []
        for e in range(n):
            self.bodies.append(
                mbs.AddObject(
                    ei.ObjectBeamGeometricallyExact2D(
                        nodeNumbers=[self.nodes[e], self.nodes[e + 1]],
                        length=float(le[e]),
                        massPerLength=float(beam.mass_per_length_kg_m[e]),
                        crossSectionInertia=float(beam.rotary_inertia_kg_m[e]),
                        bendingStiffness=float(beam.EI_Nm2[e]),
                        axialStiffness=float(beam.EA_N[e]),
                        shearStiffness=float(beam.GA_N[e]),
                        bendingDamping=tau * float(beam.EI_Nm2[e]),
                        axialDamping=tau * float(beam.EA_N[e]),
                        shearDamping=tau * float(beam.GA_N[e]),
                    )
                )
            )
        m_ground = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
        for c in range(3):
            m = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=self.nodes[0], coordinate=c))
            mbs.AddObject(ei.CoordinateConstraint(markerNumbers=[m_ground, m]))
        tip = self.nodes[-1]
        # the pressure couple: +M at the span's far end, -M at its near end (absorbed by the
        # clamp when the span starts at the base)
        first, stop = (0, n) if beam.moment_elements is None else beam.moment_elements
        m_end = mbs.AddMarker(ei.MarkerNodeRigid(nodeNumber=self.nodes[stop]))
        self.moment_load = mbs.AddLoad(
            ei.LoadTorqueVector(markerNumber=m_end, loadVector=[0.0, 0.0, float(moment)])
        )
        if first > 0:
            m_start = mbs.AddMarker(ei.MarkerNodeRigid(nodeNumber=self.nodes[first]))
            mbs.AddLoad(
                ei.LoadTorqueVector(markerNumber=m_start, loadVector=[0.0, 0.0, -float(moment)])
            )
        gravity = [settings.gravity_axial, settings.gravity_bending, 0.0]
        if any(gravity):
            for body in self.bodies:
                mb = mbs.AddMarker(ei.MarkerBodyMass(bodyNumber=body))
                mbs.AddLoad(ei.LoadMassProportional(markerNumber=mb, loadVector=gravity))
        if settings.payload_kg > 0:
            payload = mbs.AddObject(ei.ObjectMassPoint2D(mass=settings.payload_kg, nodeNumber=tip))
            if any(gravity):
                mp = mbs.AddMarker(ei.MarkerBodyMass(bodyNumber=payload))
                mbs.AddLoad(ei.LoadMassProportional(markerNumber=mp, loadVector=gravity))
        self.plate = None
        if blocking:
            m_tip_y = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=tip, coordinate=1))
            self.plate = mbs.AddObject(ei.CoordinateConstraint(markerNumbers=[m_ground, m_tip_y]))
        mbs.Assemble()

    def simulation_settings(self, settings: FemSettings):
        exu = self.exu
        ss = exu.SimulationSettings()
        ss.solution.file.write = False  # no hidden file writes (default: solution/...)
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        ss.staticSolver.verboseMode = 0
        ss.staticSolver.numberOfLoadSteps = settings.load_steps
        ss.timeIntegration.verboseMode = 0
        return ss

    def tip_state(self) -> tuple[np.ndarray, float]:
        out = self.exu.OutputVariableType
        pos = np.asarray(self.mbs.GetNodeOutput(self.nodes[-1], out.Position), float)[:2]
        phi = float(np.asarray(self.mbs.GetNodeOutput(self.nodes[-1], out.Coordinates))[2])
        return pos, phi

    def plate_force(self) -> float:
        """Force the tip exerts on the plate along the bending direction (N): the negative of
        the constraint's force on the tip (Exudyn's Lagrange multiplier)."""
        lam = self.mbs.GetObjectOutput(self.plate, self.exu.OutputVariableType.Force)
        return -float(np.asarray(lam).ravel()[0])


@contextmanager
def quiet_exudyn(exu):
    """Exudyn writes solver banners and failures to the console; library code must not print.
    Used by every Exudyn model in fabkit (this beam and ``control.sim.exudyn_arm``)."""
    before = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            yield
    finally:
        exu.config.printToConsole = before


def _run(model: _Model, solve, ss, what: str) -> bool:
    with quiet_exudyn(model.exu):
        try:
            return bool(solve(model.mbs, ss))
        except model.exu.SolverError as exc:  # Exudyn raises on a failed Newton solve
            log.debug("%s failed: %s", what, exc)
            return False


#: Retries of a failed static solve: (relative Newton tolerance, load-step multiplier, residual
#: floor from round-off). Exudyn's default 1e-8 is not reachable for a stiff film beam against
#: the plate constraint (measured on the default ribbed segment); 1e-6 still resolves angles to
#: ~1e-10 rad there. At small loads (tip angles under ~1e-3 rad) the residual stalls at its
#: round-off floor, above Exudyn's absolute tolerance (1e-10): the last retries accept that floor.
STATIC_RETRIES = ((None, 1, False), (1e-6, 1, False), (1e-6, 1, True), (1e-6, 4, True))
#: The Newton residual's round-off floor over ``eps * max(EA)``: measured 20-64 on the five
#: default morphologies (the smallest absolute tolerance at which a 1 Pa solve converges); the
#: margin of ~15 keeps it reachable. A residual at the floor moves the tip angle by < 1e-9 rad.
RESIDUAL_FLOOR_FACTOR = 1000.0


def residual_floor(beam: BeamModel) -> float:
    """Absolute Newton tolerance a static solve of ``beam`` can reach: round-off in its stiffest
    axial term, ``RESIDUAL_FLOOR_FACTOR * eps * max(EA)``."""
    return RESIDUAL_FLOOR_FACTOR * float(np.finfo(float).eps) * float(np.max(beam.EA_N))


def _solve_static(beam: BeamModel, settings: FemSettings, moment: float, blocking: bool):
    if moment == 0.0 and settings.gravity_axial == 0.0 and settings.gravity_bending == 0.0:
        # unloaded: the straight reference state is the exact solution (Exudyn's Newton
        # residual norm is zero there and it reports a failure)
        return np.array([beam.length_m, 0.0]), 0.0, 0.0
    for tolerance, factor, floor in STATIC_RETRIES:
        model = _Model(beam, settings, moment, blocking)
        ss = model.simulation_settings(settings)
        ss.staticSolver.numberOfLoadSteps = settings.load_steps * factor
        if tolerance is not None:
            ss.staticSolver.newton.relativeTolerance = tolerance
        if floor:
            newton = ss.staticSolver.newton
            newton.absoluteTolerance = max(newton.absoluteTolerance, residual_floor(beam))
        ok = _run(model, model.exu.SolveStatic, ss, "static solve")
        if ok:
            break
    if not ok:
        steps = sorted({settings.load_steps * f for _, f, _ in STATIC_RETRIES})
        raise SolverError(
            f"static beam solve did not converge for M = {moment:.4g} N m with "
            f"{' or '.join(map(str, steps))} load steps",
            hint="raise the load steps (FemSettings.load_steps) or the elements (--elements)",
        )
    pos, phi = model.tip_state()
    force = model.plate_force() if blocking else float("nan")
    return pos, phi, force


def _check_length(length_m: float) -> None:
    finite_number("length_m", length_m, above=0.0, unit="m")


def _check_beam(beam: BeamModel) -> None:
    for name in ("EI_Nm2", "EA_N", "GA_N"):
        values = getattr(beam, name)
        if not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise ValidationError(
                f"beam.{name}: every element needs a positive finite value", parameter=name
            )


def bend(
    beam: BeamModel,
    pressures_pa: np.ndarray,
    settings: FemSettings | None = None,
    *,
    blocking: bool = False,
    moments_Nm: np.ndarray | None = None,
) -> FemResult:
    """Static tip angle (and blocking force) for each pressure, ``M = G p`` over the chamber
    span (``beam.moment_elements``; the whole beam, a tip moment, when it is ``None``). With
    ``blocking`` each pressure is solved twice: free (``angle_rad``, ``tip_position_m``) and
    against the plate (``blocking_force_N``, ``blocked_angle_rad``).

    ``moments_Nm`` overrides the pressure law (for tests against analytic moments)."""
    settings = settings if settings is not None else FemSettings()
    _check_beam(beam)
    pressures = np.atleast_1d(np.asarray(pressures_pa, float))
    if pressures.ndim != 1:
        raise ValidationError(
            f"pressures_pa has shape {pressures.shape}: expected a list of pressures",
            parameter="pressures_pa",
        )
    moments = (
        beam.actuation_gain_Nm_per_Pa * pressures
        if moments_Nm is None
        else np.atleast_1d(np.asarray(moments_Nm, float))
    )
    if moments.shape != pressures.shape:
        raise ValidationError(
            f"moments_Nm has {moments.size} values for {pressures.size} pressures",
            parameter="moments_Nm",
        )
    angles = np.zeros(pressures.size)
    tips = np.zeros((pressures.size, 2))
    forces = np.zeros(pressures.size)
    blocked_angles = np.zeros(pressures.size)
    blocked_tips = np.zeros((pressures.size, 2))
    for i, m in enumerate(moments):
        tips[i], angles[i], _ = _solve_static(beam, settings, float(m), False)
        if blocking:
            blocked_tips[i], blocked_angles[i], forces[i] = _solve_static(
                beam, settings, float(m), True
            )
    log.debug("bend: %d pressures, %d elements", pressures.size, beam.elements)
    return FemResult(
        bending_stiffness_Nm2=beam.bending_stiffness_Nm2,
        length_m=beam.length_m,
        actuation_gain_Nm_per_Pa=beam.actuation_gain_Nm_per_Pa,
        pressure_pa=pressures,
        moment_Nm=moments,
        angle_rad=angles,
        tip_position_m=tips,
        blocking_force_N=forces if blocking else None,
        blocked_angle_rad=blocked_angles if blocking else None,
        blocked_tip_position_m=blocked_tips if blocking else None,
        settings=settings,
        source=beam.source,
        moment_compliance_rad_per_Nm=beam.moment_compliance_rad_per_Nm,
    )


def step_response(
    beam: BeamModel,
    moment_Nm: float,
    settings: FemSettings | None = None,
    *,
    duration_s: float = 2.0,
    steps: int = 2000,
) -> StepResponse:
    """Tip angle after a moment step at t = 0 from rest (generalised-alpha integration, with
    the Kelvin-Voigt damping of ``settings.damping_time_s``)."""
    settings = settings if settings is not None else FemSettings()
    _check_beam(beam)
    if not np.any(beam.mass_per_length_kg_m > 0) and settings.payload_kg == 0:
        raise ValidationError("a step response needs mass", parameter="mass_per_length_kg_m")
    duration_s = finite_number("duration_s", duration_s, above=0.0, unit="s")
    steps = whole_number("steps", steps, 1)
    if np.ndim(moment_Nm) != 0 or not math.isfinite(float(moment_Nm)):
        raise ValidationError(
            f"moment_Nm = {moment_Nm!r}: one finite moment (N m) per step response",
            parameter="moment_Nm",
            value=moment_Nm,
        )
    moment_Nm = float(moment_Nm)
    _, static_angle, _ = _solve_static(beam, settings, moment_Nm, False)
    model = _Model(beam, settings, moment_Nm, False)
    from exudyn import itemInterface as ei

    sensor = model.mbs.AddSensor(
        ei.SensorNode(
            nodeNumber=model.nodes[-1],
            outputVariableType=model.exu.OutputVariableType.Coordinates,
            storeInternal=True,
            writeToFile=False,
        )
    )
    model.mbs.Assemble()
    ss = model.simulation_settings(settings)
    ss.timeIntegration.endTime = float(duration_s)
    ss.timeIntegration.numberOfSteps = int(steps)
    # start from rest with zero accelerations: Exudyn's consistent initial accelerations kick a
    # stiff beam the wrong way on the first step (a 0.1 m beam, EI 1e-3 N m^2, 1e-4 N m step:
    # -0.034 rad against +0.010 static at 200 steps; max error against a 20000-step run 0.034
    # rad with them, 2.4e-4 rad without, 3.5e-4 against 2.2e-5 at 2000 steps)
    ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = False
    ss.solution.sensors.writePeriod = float(duration_s) / steps
    ok = _run(model, model.exu.SolveDynamic, ss, "dynamic solve")
    if not ok:
        raise SolverError(f"dynamic beam solve failed for a {moment_Nm:.4g} N m step")
    data = np.asarray(model.mbs.GetSensorStoredData(sensor), float)
    return StepResponse(
        time_s=data[:, 0],
        angle_rad=data[:, 3],
        static_angle_rad=static_angle,
        moment_Nm=float(moment_Nm),
    )


def analyze_fem(
    actuator,
    pressures_pa: np.ndarray,
    settings: FemSettings | None = None,
    *,
    blocking: bool = False,
    side: str = "agonist",
    stations: int | None = None,
) -> FemResult:
    """Sections of a generated actuator -> beam model -> :func:`bend` (the CLI's one call)."""
    from fabkit.analysis.sections import DEFAULT_STATIONS, section_properties

    settings = settings if settings is not None else FemSettings()
    sections = section_properties(actuator, DEFAULT_STATIONS if stations is None else stations)
    beam = BeamModel.from_sections(sections, settings.elements, side)
    return bend(beam, pressures_pa, settings, blocking=blocking)
