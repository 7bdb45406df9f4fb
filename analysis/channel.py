"""Algorithm 3.1 (thesis Sec. 3.2.1): iterative deformation of a pressurised elastomer channel.

A cylindrical channel of inner diameter ``h`` and wall ``t`` is loaded by a rising pressure.
Each step, as written in the thesis::

    sigma <- p h / (2 t)                       hoop stress on the deformed geometry
    eps   <- STRAINLOOKUP(sigma)               analysis.hyperelastic.StrainLookup
    c     <- c_bar (1 + eps),  c_bar = pi (t_bar/2 + h_bar + t_bar/2)   mid-wall circumference
    h, t  <- solve { h = c/pi - t ;  pi[(h/2 + t)^2 - h^2/4] = pi[(h_bar/2 + t_bar)^2 - h_bar^2/4] }

**Closed form of the solve.** The wall area is ``pi[(h/2+t)^2 - h^2/4] = pi t (h + t)`` and the
first equation says ``h + t = c/pi = (h_bar + t_bar)(1 + eps)``. With ``D = h + t`` (mid-wall
diameter) and ``lam = 1 + eps``::

    t = t_bar / lam,        h = D_bar lam - t_bar / lam,        D_bar = h_bar + t_bar.

So the algorithm's kinematics are those of a wall in plane strain: hoop stretch ``lam`` at
mid-wall, thickness stretch ``1/lam``, no axial stretch (conserving the cross-section area
conserves volume only at constant length).

**Stress measure.** ``p h/(2t)`` uses the deformed geometry: a true (Cauchy) hoop stress. The
lookup therefore inverts the Cauchy stress of the matching deformation, by default ``planar``
(pure shear, stretches ``(lam, 1, 1/lam)``) -- exactly the kinematics the solve step imposes.
``uniaxial`` (a free-length tube whose wall also shortens) is available for comparison; it is
softer by 25 % at small strain (``E`` instead of the plane-strain ``4E/3``).

**Pressure.** The thesis starts at ``p_c = p_atm``. The wall is loaded by the pressure
*difference* across it, so fabkit uses GAUGE pressure ``p - p_atm`` in the hoop stress (an
absolute 101 kPa would pre-stress an Ecoflex channel far beyond its shear modulus at rest).
Results hold gauge ``pressure_pa``; ``absolute_pressure_pa`` adds ``p_atm_pa``. The extracted
thesis text omits the increment line; fabkit records the rest state as step 0 and then, each
step, adds ``increments[i]`` before evaluating the stress (so the last step is at ``p >= p_max``).

**Stops.** ``"p_max"``; ``"rupture"`` when the stress passes the lookup's rupture limit; and
``"instability"`` when the next pressure has no equilibrium on the rising branch: the
equilibrium of the iteration, ``p_eq(lam) = 2 t_bar sigma(lam) / (D_bar lam^2 - t_bar)``, has a
maximum (the limit point, ``dp/dh = 0``) above which the tube balloons; or the stress passes a
limit point of the material curve itself. Rows after the stop are not computed.

Units are SI (m, Pa). :func:`deform_channels` is vectorised over channels (inputs of shape
``(m,)``, outputs ``(m, steps + 1)``); :func:`deform_channel_reference` is the plain scalar loop
it is tested against (STYLE.md item 10).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabkit.analysis.hyperelastic import StrainLookup, strain_lookup
from fabkit.errors import ValidationError
from fabkit.params import finite_number, whole_number
from fabkit.units import m_to_mm

__all__ = [
    "P_ATM_PA",
    "STOP_REASONS",
    "ChannelBatch",
    "ChannelResult",
    "analyze_channel",
    "channel_plot_png",
    "deform_channel",
    "deform_channel_reference",
    "deform_channels",
    "limit_pressure",
    "solve_geometry",
]

# ISO 2533 standard atmosphere at sea level
P_ATM_PA = 101325.0
STOP_REASONS: tuple[str, ...] = ("p_max", "rupture", "instability")
# relative slack on "p >= p_max" so a cumulative sum of increments that rounds to just below
# p_max (floating point, ~1e-16 per add) still ends the loop on the intended step
PRESSURE_RTOL = 1e-12
# coarse samples of the limit-point condition before bisection; with the lookup's range
# (stretch <= 21) the spacing is <= 0.16, far below the width of any limit-point bracket of
# the database fits (checked against a dense table scan in tests)
LIMIT_SAMPLES = 128
LIMIT_BISECTIONS = 60


# --------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class ChannelResult:
    """Algorithm 3.1 for one channel; arrays per step (step 0 is the rest state), SI units."""

    pressure_pa: np.ndarray  # gauge pressure
    diameter_m: np.ndarray  # inner diameter h
    wall_m: np.ndarray  # wall thickness t
    strain: np.ndarray  # mid-wall engineering hoop strain eps
    stress_pa: np.ndarray  # hoop stress sigma = p h_prev / (2 t_prev) (Cauchy)
    area_m2: np.ndarray  # enclosed lumen area pi h^2 / 4
    stopped: str  # "p_max", "rupture" or "instability"
    stop_index: int  # index of the last computed step
    limit_pressure_pa: float  # equilibrium limit pressure (inf when none below rupture)
    material: str | None
    model: str
    mode: str
    fit_max_strain: float | None = None
    p_atm_pa: float = P_ATM_PA

    @property
    def absolute_pressure_pa(self) -> np.ndarray:
        return self.pressure_pa + self.p_atm_pa

    @property
    def material_area_m2(self) -> np.ndarray:
        """Wall cross-section ``pi t (h + t)``; Algorithm 3.1 conserves it."""
        return math.pi * self.wall_m * (self.diameter_m + self.wall_m)

    @property
    def extrapolated(self) -> np.ndarray:
        """True at steps whose strain is beyond the data the fit was made on."""
        if self.fit_max_strain is None:
            return np.zeros(self.strain.shape, dtype=bool)
        return self.strain > self.fit_max_strain

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready arrays and stop reason (the CLI's ``--json``)."""
        return {
            "pressure_pa": self.pressure_pa.tolist(),
            "diameter_m": self.diameter_m.tolist(),
            "wall_m": self.wall_m.tolist(),
            "strain": self.strain.tolist(),
            "stress_pa": self.stress_pa.tolist(),
            "area_m2": self.area_m2.tolist(),
            "stopped": self.stopped,
            "material": self.material,
            "model": self.model,
        }


@dataclass(frozen=True)
class ChannelBatch:
    """Algorithm 3.1 for ``m`` channels: arrays ``(m, steps + 1)``, NaN after each stop."""

    pressure_pa: np.ndarray
    diameter_m: np.ndarray
    wall_m: np.ndarray
    strain: np.ndarray
    stress_pa: np.ndarray
    area_m2: np.ndarray
    stopped: tuple[str, ...]
    stop_index: np.ndarray  # (m,) int
    limit_pressure_pa: np.ndarray  # (m,)
    material: str | None
    model: str
    mode: str
    fit_max_strain: float | None = None
    p_atm_pa: float = P_ATM_PA

    def __len__(self) -> int:
        return len(self.stopped)

    def __getitem__(self, index: int) -> ChannelResult:
        end = int(self.stop_index[index]) + 1
        return ChannelResult(
            pressure_pa=self.pressure_pa[index, :end].copy(),
            diameter_m=self.diameter_m[index, :end].copy(),
            wall_m=self.wall_m[index, :end].copy(),
            strain=self.strain[index, :end].copy(),
            stress_pa=self.stress_pa[index, :end].copy(),
            area_m2=self.area_m2[index, :end].copy(),
            stopped=self.stopped[index],
            stop_index=end - 1,
            limit_pressure_pa=float(self.limit_pressure_pa[index]),
            material=self.material,
            model=self.model,
            mode=self.mode,
            fit_max_strain=self.fit_max_strain,
            p_atm_pa=self.p_atm_pa,
        )

    @property
    def steps_computed(self) -> int:
        """Channel steps actually computed (rest states excluded)."""
        return int(np.sum(self.stop_index))


# --------------------------------------------------------------------------------------------
# pieces


def _positive(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValidationError(
            f"{name} = {value!r}: expected a number or a 1-D array of numbers",
            parameter=name,
            value=value,
        ) from None
    bad = ~(np.isfinite(arr) & (arr > 0))
    if arr.ndim != 1 or arr.size == 0:
        raise ValidationError(
            f"{name}: expected a number or a 1-D array, got shape {arr.shape}", parameter=name
        )
    if np.any(bad):
        v = float(arr[bad][0])
        raise ValidationError(f"{name} = {v}: must be finite and > 0", parameter=name, value=v)
    return arr


def _broadcast(**arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays broadcast together; ValidationError naming their shapes when they do not."""
    try:
        return [a.copy() for a in np.broadcast_arrays(*arrays.values())]
    except ValueError:
        shapes = ", ".join(f"{k} {v.shape}" for k, v in arrays.items())
        raise ValidationError(
            f"{shapes}: channels must come one value each, or one value for all",
            parameter=next(iter(arrays)),
        ) from None


def _atmosphere(p_atm_pa: float) -> float:
    """The ambient pressure, absolute (Pa)."""
    return finite_number("p_atm_pa", p_atm_pa, above=0.0, unit="Pa, absolute")


def solve_geometry(diameter0_m: Any, wall0_m: Any, strain: Any) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form solve step of Algorithm 3.1: ``(h, t)`` at mid-wall hoop strain ``strain``.

    ``t = t0 / lam``, ``h = (h0 + t0) lam - t0 / lam`` with ``lam = 1 + strain``; this satisfies
    ``h = c/pi - t`` with ``c = pi (h0 + t0) lam`` and conserves ``pi t (h + t)``.
    """
    h0 = np.asarray(diameter0_m, dtype=float)
    t0 = np.asarray(wall0_m, dtype=float)
    lam = 1.0 + np.asarray(strain, dtype=float)
    t = t0 / lam
    return (h0 + t0) * lam - t, t


def limit_pressure(
    diameter_m: Any, wall_m: Any, lookup: StrainLookup
) -> tuple[np.ndarray, np.ndarray]:
    """Limit (maximum equilibrium) pressure and its stretch for each channel, vectorised.

    The fixed point of Algorithm 3.1 at pressure ``p`` satisfies
    ``p = p_eq(lam) = 2 t0 sigma(lam) / (D0 lam^2 - t0)`` with ``D0 = h0 + t0``; its first
    maximum on the lookup's range solves ``sigma'(lam) (lam^2 - r) = 2 lam sigma(lam)``,
    ``r = t0 / D0``. Found by sampling that condition and bisecting the first sign change.
    Channels without a maximum below the lookup's top get ``(inf, nan)``.
    """
    h0 = _positive("diameter_m", diameter_m)
    t0 = _positive("wall_m", wall_m)
    h0, t0 = _broadcast(diameter_m=h0, wall_m=t0)
    d0 = h0 + t0
    r = t0 / d0

    def cond(lam: np.ndarray, rr: np.ndarray) -> np.ndarray:
        sigma = np.interp(lam, lookup.stretch_table, lookup.stress_table)
        return lookup.slope(lam) * (lam**2 - rr) - 2.0 * lam * sigma

    grid = np.linspace(1.0, lookup.top_stretch, LIMIT_SAMPLES)
    values = cond(grid[None, :], r[:, None])
    falling = values <= 0.0
    has = falling.any(axis=1)
    first = np.argmax(falling, axis=1)
    lo = grid[np.maximum(first - 1, 0)]
    hi = grid[first]
    for _ in range(LIMIT_BISECTIONS):
        mid = 0.5 * (lo + hi)
        up = cond(mid, r) > 0.0
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
    lam = 0.5 * (lo + hi)
    sigma = np.interp(lam, lookup.stretch_table, lookup.stress_table)
    p = 2.0 * t0 * sigma / (d0 * lam**2 - t0)
    return np.where(has, p, np.inf), np.where(has, lam, np.nan)


def _iterations(iterations: Any) -> int:
    return whole_number("iterations", iterations, 1)


def _schedule(p_max: np.ndarray, m: int, steps: int, increments: Any) -> np.ndarray:
    """Gauge pressures ``(m, n + 1)`` per step, starting at 0."""
    if increments is None:
        steps = whole_number("steps", steps, 1)
        frac = np.arange(steps + 1, dtype=float) / steps
        return np.broadcast_to(p_max[:, None] * frac[None, :], (m, steps + 1)).copy()
    inc = np.asarray(increments, dtype=float)
    if inc.ndim == 1:
        inc = np.broadcast_to(inc, (m, inc.size))
    if inc.ndim != 2 or inc.shape[0] != m or inc.shape[1] == 0:
        raise ValidationError(
            f"increments: expected shape (n,) or ({m}, n), got {np.shape(increments)}",
            parameter="increments",
        )
    if not np.all(np.isfinite(inc) & (inc > 0)):
        raise ValidationError("increments must all be finite and > 0 Pa", parameter="increments")
    pressures = np.concatenate([np.zeros((m, 1)), np.cumsum(inc, axis=1)], axis=1)
    short = pressures[:, -1] < p_max * (1.0 - PRESSURE_RTOL)
    if np.any(short):
        j = int(np.argmax(short))
        raise ValidationError(
            f"increments sum to {pressures[j, -1]:.6g} Pa, below p_max_pa = {p_max[j]:.6g} Pa",
            parameter="increments",
        )
    return pressures


# --------------------------------------------------------------------------------------------
# the algorithm


def deform_channels(
    diameter_m: Any,
    wall_m: Any,
    lookup: StrainLookup,
    p_max_pa: Any,
    *,
    steps: int = 100,
    increments: Any = None,
    iterations: int = 1,
    p_atm_pa: float = P_ATM_PA,
) -> ChannelBatch:
    """Algorithm 3.1 for many channels at once (shapes ``(m,)`` broadcast together).

    ``p_max_pa`` is gauge pressure. Without ``increments`` the pressure rises in ``steps``
    equal increments to ``p_max_pa``; ``increments`` (Pa, shape ``(n,)`` or ``(m, n)``) is the
    thesis' vector ``Delta p_c`` and must reach ``p_max_pa``. ``iterations`` is the number of
    stress -> strain -> geometry passes per pressure step: 1 is Algorithm 3.1 as written (the
    stress uses the previous step's geometry, so the strain lags the equilibrium, most near the
    limit point); more passes converge to the equilibrium ``p = p_eq(lam)``.
    """
    iterations = _iterations(iterations)
    h0 = _positive("diameter_m", diameter_m)
    t0 = _positive("wall_m", wall_m)
    p_max = _positive("p_max_pa", p_max_pa)
    h0, t0, p_max = _broadcast(diameter_m=h0, wall_m=t0, p_max_pa=p_max)
    p_atm_pa = _atmosphere(p_atm_pa)
    m = h0.size
    pressures = _schedule(p_max, m, steps, increments)
    n = pressures.shape[1] - 1
    p_star, _ = limit_pressure(h0, t0, lookup)
    top = lookup.top_stress_pa
    over_code = STOP_REASONS.index(lookup.top_reason)

    out = {k: np.full((m, n + 1), np.nan) for k in ("p", "h", "t", "e", "s")}
    out["p"][:, 0], out["h"][:, 0], out["t"][:, 0] = 0.0, h0, t0
    out["e"][:, 0], out["s"][:, 0] = 0.0, 0.0
    code = np.full(m, -1)
    stop = np.zeros(m, dtype=int)
    active = np.ones(m, dtype=bool)
    h, t = h0.copy(), t0.copy()
    for i in range(1, n + 1):
        if not active.any():
            break
        p = pressures[:, i]
        unstable = active & (p > p_star)
        code[unstable], stop[unstable] = STOP_REASONS.index("instability"), i - 1
        active &= ~unstable
        h_new, t_new = h, t
        for _ in range(iterations):
            sigma = p * h_new / (2.0 * t_new)
            over = active & (sigma > top)
            code[over], stop[over] = over_code, i - 1
            active &= ~over
            eps = lookup.strain(np.minimum(sigma, top))
            h_new, t_new = solve_geometry(h0, t0, eps)
        rows = active
        out["p"][rows, i], out["h"][rows, i], out["t"][rows, i] = p[rows], h_new[rows], t_new[rows]
        out["e"][rows, i], out["s"][rows, i] = eps[rows], sigma[rows]
        h, t = np.where(rows, h_new, h), np.where(rows, t_new, t)
        done = active & (p >= p_max * (1.0 - PRESSURE_RTOL))
        code[done], stop[done] = STOP_REASONS.index("p_max"), i
        active &= ~done
    return ChannelBatch(
        pressure_pa=out["p"],
        diameter_m=out["h"],
        wall_m=out["t"],
        strain=out["e"],
        stress_pa=out["s"],
        area_m2=math.pi * out["h"] ** 2 / 4.0,
        stopped=tuple(STOP_REASONS[c] for c in code),
        stop_index=stop,
        limit_pressure_pa=p_star,
        material=lookup.material,
        model=lookup.model.name,
        mode=lookup.mode,
        fit_max_strain=lookup.model.max_strain,
        p_atm_pa=p_atm_pa,
    )


def deform_channel(
    diameter_m: float,
    wall_m: float,
    lookup: StrainLookup,
    p_max_pa: float,
    *,
    steps: int = 100,
    increments: Any = None,
    iterations: int = 1,
    p_atm_pa: float = P_ATM_PA,
) -> ChannelResult:
    """Algorithm 3.1 for one channel (the vectorised path with ``m = 1``)."""
    for name, value in (("diameter_m", diameter_m), ("wall_m", wall_m), ("p_max_pa", p_max_pa)):
        if np.ndim(value) != 0:
            raise ValidationError(f"{name}: expected a number", parameter=name)
    batch = deform_channels(
        diameter_m,
        wall_m,
        lookup,
        p_max_pa,
        steps=steps,
        increments=increments,
        iterations=iterations,
        p_atm_pa=p_atm_pa,
    )
    return batch[0]


def _reference_limit_pressure(h0: float, t0: float, lookup: StrainLookup) -> float:
    """First maximum of ``p_eq`` by scanning the lookup table (independent of the bisection)."""
    lam, sigma = lookup.stretch_table, lookup.stress_table
    q = sigma / ((h0 + t0) * lam**2 - t0)
    falls = np.nonzero(np.diff(q) <= 0)[0]
    return math.inf if falls.size == 0 else 2.0 * t0 * float(q[falls[0]])


def deform_channel_reference(
    diameter_m: float,
    wall_m: float,
    lookup: StrainLookup,
    p_max_pa: float,
    *,
    steps: int = 100,
    increments: Any = None,
    iterations: int = 1,
    p_atm_pa: float = P_ATM_PA,
) -> ChannelResult:
    """Plain scalar loop of Algorithm 3.1, line by line; the reference for the fast path."""
    h_bar = float(_positive("diameter_m", diameter_m)[0])
    t_bar = float(_positive("wall_m", wall_m)[0])
    p_max = float(_positive("p_max_pa", p_max_pa)[0])
    p_atm_pa = _atmosphere(p_atm_pa)
    iterations = _iterations(iterations)
    schedule = _schedule(np.array([p_max]), 1, steps, increments)[0]
    p_star = _reference_limit_pressure(h_bar, t_bar, lookup)
    c_bar = math.pi * (t_bar / 2 + h_bar + t_bar / 2)  # circumference of the channel (mid-wall)
    wall_area = math.pi * ((h_bar / 2 + t_bar) ** 2 - h_bar**2 / 4)
    h, t = h_bar, t_bar
    rows = [(0.0, h, t, 0.0, 0.0)]
    stopped = ""
    for i in range(1, len(schedule)):
        p = float(schedule[i])
        if p > p_star:
            stopped = "instability"
            break
        h_new, t_new = h, t
        for _ in range(iterations):
            sigma = p * h_new / (2 * t_new)
            if sigma > lookup.top_stress_pa:
                stopped = lookup.top_reason
                break
            eps = float(lookup.strain(sigma))
            c = c_bar * (1 + eps)
            # solve {h = c/pi - t ; pi t (h + t) = wall_area}: h + t = c/pi, so t = wall_area/c
            t_new = wall_area / c
            h_new = c / math.pi - t_new
        if stopped:
            break
        h, t = h_new, t_new
        rows.append((p, h, t, eps, sigma))
        if p >= p_max * (1.0 - PRESSURE_RTOL):
            stopped = "p_max"
            break
    cols = [np.array(c) for c in zip(*rows, strict=True)]
    return ChannelResult(
        pressure_pa=cols[0],
        diameter_m=cols[1],
        wall_m=cols[2],
        strain=cols[3],
        stress_pa=cols[4],
        area_m2=math.pi * cols[1] ** 2 / 4.0,
        stopped=stopped,
        stop_index=len(rows) - 1,
        limit_pressure_pa=p_star,
        material=lookup.material,
        model=lookup.model.name,
        mode=lookup.mode,
        fit_max_strain=lookup.model.max_strain,
        p_atm_pa=p_atm_pa,
    )


def analyze_channel(
    material: str,
    diameter_m: float,
    wall_m: float,
    p_max_pa: float,
    *,
    steps: int = 100,
    model: str | None = None,
    mode: str = "planar",
    iterations: int = 1,
) -> ChannelResult:
    """Algorithm 3.1 for a channel cast in ``material`` (best fit unless ``model`` is named)."""
    lookup = strain_lookup(material, model, mode=mode)
    return deform_channel(diameter_m, wall_m, lookup, p_max_pa, steps=steps, iterations=iterations)


def channel_plot_png(result: ChannelResult, *, dpi: int = 110) -> bytes:
    """Inner diameter and wall thickness (mm) against gauge pressure (kPa); PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=dpi)
    kpa = result.pressure_pa / 1e3
    ax.plot(kpa, m_to_mm(result.diameter_m), color="C0", label="inner diameter h")
    ax.set_xlabel("gauge pressure (kPa)")
    ax.set_ylabel("inner diameter (mm)", color="C0")
    ax2 = ax.twinx()
    ax2.plot(kpa, m_to_mm(result.wall_m), color="C1", label="wall t")
    ax2.set_ylabel("wall thickness (mm)", color="C1")
    name = result.material or "channel"
    ax.set_title(f"Algorithm 3.1: {name}, {result.model} ({result.mode}); stop: {result.stopped}")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
