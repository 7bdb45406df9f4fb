"""Inflation of a thick-walled hyperelastic tube in plane strain (exact, no thin-wall step).

Algorithm 3.1 (:mod:`fabkit.analysis.channel`) is a thin-wall model: one hoop stress
``p h / (2 t)`` for the whole wall and one mid-wall stretch. The chambers of the generated
segments are not thin: the default cylindrical channel (2.8 mm) sits under a 3.85 mm outer
wall, the ribbed slots under a 2.4 mm skin (``t / r`` 2.75 and 3.2). There the hoop stretch
falls steeply through the wall and the inner surface, where a channel tears first, is stretched
far more than the mid-wall stretch that Algorithm 3.1 reports (the cylindrical segment's
Ecoflex channel at 21.4 kPa, Algorithm 3.1 converged at each step, ``fabkit analyze channel
--diameter 2.8mm --wall 3.85mm --p-max 21.4kPa --iterations 200``: mid-wall strain 1.29 while
its own lumen has widened 4.85 times).

This module solves the same tube exactly (Ogden, *Non-linear Elastic Deformations*, 1984,
Sec. 5.3.2; Haughton and Ogden, J. Mech. Phys. Solids 27, 1979). Reference inner and outer
radii ``A``, ``B``; deformed ``a``, ``b``; incompressible material, no axial stretch (the
kinematics Algorithm 3.1 also imposes). Incompressibility fixes every radius from the inner one:

    r^2 - a^2 = R^2 - A^2,     lam(R) = r / R   (hoop stretch; radial 1/lam, axial 1)

and radial equilibrium ``d sigma_rr / dr = (sigma_tt - sigma_rr) / r`` with ``sigma_rr(a) = -p``,
``sigma_rr(b) = 0`` integrates to

    p = integral_{lam_b}^{lam_a}  S(lam) / (lam (lam^2 - 1))  d lam,
    lam_b^2 = 1 + (lam_a^2 - 1) (A / B)^2,

where ``S = sigma_tt - sigma_rr`` is the pure-shear (planar) Cauchy stress of the material's
fit, the same curve Algorithm 3.1's STRAINLOOKUP inverts. For a neo-Hookean solid
``p = mu [ln(lam_a / lam_b) + 1/(2 lam_b^2) - 1/(2 lam_a^2)]``; as ``(B - A) / A -> 0`` the
integral tends to Algorithm 3.1's equilibrium ``S(lam) t_0 / (A lam^2)`` (both are tests).

The pressure is tabulated over the inner stretch and inverted on its rising branch. Material
area ``pi (b^2 - a^2)`` is conserved exactly by construction. Stops, checked at the inner
surface (the most stretched fibre): ``"rupture"`` (or ``"instability"`` of the material curve)
where the lookup's planar curve ends, i.e. where Algorithm 3.1 would stop for that stretch;
``"instability"`` when the tube's own pressure has a maximum (a limit point: the tube balloons);
else ``"p_max"``. Gauge pressure, SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fabkit.analysis.hyperelastic import StrainLookup
from fabkit.errors import ValidationError

__all__ = ["ThickTubeResult", "inflate_thick_tube", "thick_tube_pressure"]

#: Gauss-Legendre nodes of the wall integral; its integrand is smooth (finite at lam = 1), so
#: 24 nodes reach machine precision for the neo-Hookean closed form (checked in the tests).
QUADRATURE_NODES = 24
#: Inner-stretch samples of the pressure table; linear interpolation between them keeps the
#: inverted stretch within ~1e-6 of the exact root (checked against the closed form).
TABLE_POINTS = 4000


@dataclass(frozen=True, eq=False)
class ThickTubeResult:
    """One inflation on a rising gauge-pressure grid (arrays ``(steps + 1,)``, SI).

    ``diameter_m`` is the lumen (inner) diameter, ``wall_m`` the wall ``b - a``, ``strain`` the
    inner-surface hoop strain (the largest in the wall), ``outer_strain`` the outer surface's,
    ``stress_pa`` the inner-surface hoop Cauchy stress ``S(lam_a) - p``, ``area_m2`` the lumen
    cross-section. ``stopped`` is ``"p_max"``, ``"rupture"`` or ``"instability"``.
    """

    pressure_pa: np.ndarray
    diameter_m: np.ndarray
    wall_m: np.ndarray
    strain: np.ndarray
    outer_strain: np.ndarray
    stress_pa: np.ndarray
    area_m2: np.ndarray
    stopped: str

    @property
    def material_area_m2(self) -> np.ndarray:
        """``pi (b^2 - a^2)``: the wall's cross-section, constant in plane strain."""
        a = self.diameter_m / 2.0
        return math.pi * ((a + self.wall_m) ** 2 - a**2)


def _check_tube(diameter0_m: float, wall0_m: float) -> None:
    for name, value in (("diameter0_m", diameter0_m), ("wall0_m", wall0_m)):
        if not (math.isfinite(value) and value > 0):
            raise ValidationError(
                f"{name} = {value}: a tube needs a finite, positive size",
                parameter=name,
                value=value,
            )


def _outer_stretch(lam_a: np.ndarray, ratio: float) -> np.ndarray:
    """``lam_b`` from ``lam_a`` for ``ratio = A / B`` (incompressibility, plane strain)."""
    return np.sqrt(1.0 + (lam_a**2 - 1.0) * ratio**2)


def thick_tube_pressure(
    lookup: StrainLookup, diameter0_m: float, wall0_m: float, inner_stretch
) -> np.ndarray:
    """Gauge pressure (Pa) that holds the tube at inner hoop stretch ``inner_stretch``
    (vectorised; the integral of the module docstring)."""
    _check_tube(diameter0_m, wall0_m)
    lam_a = np.atleast_1d(np.asarray(inner_stretch, float))
    if np.any(~np.isfinite(lam_a)) or np.any(lam_a < 1.0):
        raise ValidationError(
            "inner_stretch must be finite and >= 1 (the tube only inflates)",
            parameter="inner_stretch",
        )
    ratio = (diameter0_m / 2.0) / (diameter0_m / 2.0 + wall0_m)
    lam_b = _outer_stretch(lam_a, ratio)
    x, w = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    half = 0.5 * (lam_a - lam_b)
    lam = half[:, None] * x[None, :] + 0.5 * (lam_a + lam_b)[:, None]
    s = lookup.model.stress(lam, lookup.mode, "cauchy")
    with np.errstate(invalid="ignore", divide="ignore"):
        f = s / (lam * (lam**2 - 1.0))
    # lam -> 1: S ~ S'(1) (lam - 1), so f -> S'(1) / 2; only hit when lam_a == lam_b == 1
    f = np.where(np.isfinite(f), f, 0.0)
    p = half * np.sum(w[None, :] * f, axis=1)
    return p.reshape(np.shape(inner_stretch)) if np.ndim(inner_stretch) else p


def inflate_thick_tube(
    diameter0_m: float,
    wall0_m: float,
    lookup: StrainLookup,
    p_max_pa: float,
    *,
    steps: int = 400,
) -> ThickTubeResult:
    """Inflate the tube on ``steps`` equal gauge-pressure increments up to ``p_max_pa`` or the
    first stop (module docstring); the last row lands exactly on the stop."""
    _check_tube(diameter0_m, wall0_m)
    if not (math.isfinite(p_max_pa) and p_max_pa > 0):
        raise ValidationError(
            f"p_max_pa = {p_max_pa}: must be finite and > 0", parameter="p_max_pa", value=p_max_pa
        )
    if steps < 1:
        raise ValidationError(f"steps = {steps}: must be >= 1", parameter="steps", value=steps)
    lam_top = lookup.top_stretch
    lam = np.linspace(1.0, lam_top, TABLE_POINTS)
    p = thick_tube_pressure(lookup, diameter0_m, wall0_m, lam)
    rising = np.nonzero(np.diff(p) <= 0.0)[0]
    end, stop = lam.size, lookup.top_reason
    if rising.size:
        end, stop = int(rising[0]) + 1, "instability"
    lam, p = lam[:end], p[:end]
    if p_max_pa < p[-1]:
        top, stop = p_max_pa, "p_max"
    else:
        top = float(p[-1])
    pressure = np.linspace(0.0, top, steps + 1)
    lam_a = np.interp(pressure, p, lam)
    ratio = (diameter0_m / 2.0) / (diameter0_m / 2.0 + wall0_m)
    lam_b = _outer_stretch(lam_a, ratio)
    a = lam_a * diameter0_m / 2.0
    b = lam_b * (diameter0_m / 2.0 + wall0_m)
    stress = lookup.model.stress(lam_a, lookup.mode, "cauchy") - pressure
    return ThickTubeResult(
        pressure_pa=pressure,
        diameter_m=2.0 * a,
        wall_m=b - a,
        strain=lam_a - 1.0,
        outer_strain=lam_b - 1.0,
        stress_pa=stress,
        area_m2=math.pi * a**2,
        stopped=stop,
    )
