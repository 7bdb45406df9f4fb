"""Incompressible isotropic hyperelastic models and the stress -> strain lookup of Algorithm 3.1.

The models are driven by the fits in the materials database (``fabkit.materials``), in the
conventions documented on :class:`fabkit.materials.HyperelasticFit` (all coefficients in Pa):

- neo-Hookean ``W = mu/2 (I1 - 3)``
- Mooney-Rivlin ``W = C10 (I1 - 3) + C01 (I2 - 3)``
- Yeoh ``W = C10 (I1 - 3) + C20 (I1 - 3)^2 + C30 (I1 - 3)^3``
- Ogden ``W = sum_p mu_p / alpha_p (l1^alpha_p + l2^alpha_p + l3^alpha_p - 3)``

Three homogeneous deformations are available, with ``l`` the stretch in the loading direction
and the thickness direction stress free:

- ``uniaxial``: stretches ``(l, l^-1/2, l^-1/2)``; a dog-bone test, the fits' own data;
- ``equibiaxial``: ``(l, l, l^-2)``; a balloon wall;
- ``planar`` (pure shear): ``(l, 1, 1/l)``; a wall whose length is held, as in Algorithm 3.1.

``cauchy`` is the true stress (force per deformed area), ``nominal`` the engineering stress
(force per undeformed area) ``= cauchy / l``. The small-strain Young's modulus is ``E = 3 mu0``
with ``mu0`` the initial shear modulus: ``E = 6 (C10 + C01)`` (NH: ``C10 = mu/2``; Yeoh: C10
only) and ``E = 3/2 sum mu_p alpha_p`` (Ogden) -- the same convention as the database.

:class:`StrainLookup` is the thesis' STRAINLOOKUP() (Algorithm 3.1, line 8): it tabulates the
forward curve ``stress(stretch)`` of one deformation on a fine stretch grid up to rupture,
keeps only its strictly rising part, and inverts it with ``np.interp``.
"""

from __future__ import annotations

import io
import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from fabkit.errors import SolverError, ValidationError
from fabkit.materials import HyperelasticFit, Material, get_material
from fabkit.params import finite_number, whole_number

__all__ = [
    "MEASURES",
    "MODES",
    "PREFERENCE",
    "HyperelasticModel",
    "MooneyRivlin",
    "NeoHookean",
    "Ogden",
    "StrainLookup",
    "Yeoh",
    "fits_plot_png",
    "model_for",
    "model_from_fit",
    "strain_lookup",
]

logger = logging.getLogger(__name__)

MODES: tuple[str, ...] = ("uniaxial", "equibiaxial", "planar")
MEASURES: tuple[str, ...] = ("cauchy", "nominal")
# best first: Yeoh and Ogden capture the stiffening of silicones at large strain; Mooney-Rivlin
# and neo-Hookean are small-to-moderate strain models (Marechal et al. 2021 compare them)
PREFERENCE: tuple[str, ...] = ("yeoh", "ogden", "mooney-rivlin", "neo-hookean")

# Stretch grid of the lookup table (spacing <= 1e-3). Linear interpolation recovers the strain
# of a forward-curve stress to ~1e-7 relative on rising curves and ~1e-5 next to a flat limit
# point (measured for every database fit in tests/analysis/test_hyperelastic.py).
LOOKUP_POINTS = 20001
# Upper search bound of the table when the material gives a tensile strength but no elongation
# at break: 21 is well above every elastomer's break stretch in the database (<= 10.8).
SEARCH_STRETCH = 21.0


#: Stretches are evaluated within [1 / MAX_STRETCH, MAX_STRETCH]: elastomers break below a
#: stretch of ~11 (Ecoflex 00-30 at 10, 900 % elongation), and far past it the fits' powers of
#: the stretch overflow float64 (a Yeoh fit at 1e101, or 1e-200) and come back NaN. Our choice.
MAX_STRETCH = 1e3


def _stretch_array(stretch: Any) -> np.ndarray:
    lam = np.asarray(stretch, dtype=float)
    ok = np.isfinite(lam) & (lam >= 1.0 / MAX_STRETCH) & (lam <= MAX_STRETCH)
    if not np.all(ok):
        bad = lam[~ok].ravel()[0]
        raise ValidationError(
            f"stretch = {bad}: stretches must be finite, from {1.0 / MAX_STRETCH:g} to "
            f"{MAX_STRETCH:g} (1 is undeformed)",
            parameter="stretch",
            value=float(bad),
        )
    return lam


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValidationError(
            f"mode = {mode!r}: must be one of {', '.join(MODES)}", parameter="mode", value=mode
        )
    return mode


class HyperelasticModel:
    """Shared behaviour of the model dataclasses: stresses and energies per deformation mode.

    Subclasses define ``name``, ``shear_modulus_pa`` and ``_principal(l1, l2, l3)`` returning
    the principal Cauchy stresses ``l_i dW/dl_i`` (without the hydrostatic pressure), so that
    with the thickness direction 3 stress free, ``sigma_1 = t_1 - t_3``.
    """

    name: str = ""
    max_strain: float | None = None

    @property
    def shear_modulus_pa(self) -> float:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def youngs_modulus_pa(self) -> float:
        """Small-strain Young's modulus ``E = 3 mu0`` (incompressible), in Pa."""
        return 3.0 * self.shear_modulus_pa

    def _principal(self, l1, l2, l3):  # pragma: no cover - overridden
        raise NotImplementedError

    def energy(self, stretch: Any, mode: str = "uniaxial") -> np.ndarray:
        """Strain energy density W (J/m^3) of the deformation ``mode`` at ``stretch``."""
        lam = _stretch_array(stretch)
        return self._energy(*_stretches(lam, _check_mode(mode)))

    def _energy(self, l1, l2, l3):  # pragma: no cover - overridden
        raise NotImplementedError

    def cauchy(self, stretch: Any, mode: str = "uniaxial") -> np.ndarray:
        """True (Cauchy) stress in the loading direction, Pa; vectorised over ``stretch``."""
        lam = _stretch_array(stretch)
        l1, l2, l3 = _stretches(lam, _check_mode(mode))
        t1, _, t3 = self._principal(l1, l2, l3)
        return t1 - t3

    def nominal(self, stretch: Any, mode: str = "uniaxial") -> np.ndarray:
        """Nominal (engineering) stress in the loading direction, Pa: ``cauchy / stretch``."""
        lam = _stretch_array(stretch)
        return self.cauchy(lam, mode) / lam

    def stress(self, stretch: Any, mode: str = "uniaxial", measure: str = "cauchy") -> np.ndarray:
        """``cauchy`` or ``nominal`` stress of ``mode`` at ``stretch``."""
        if measure not in MEASURES:
            raise ValidationError(
                f"measure = {measure!r}: must be one of {', '.join(MEASURES)}",
                parameter="measure",
                value=measure,
            )
        return self.cauchy(stretch, mode) if measure == "cauchy" else self.nominal(stretch, mode)

    def uniaxial_cauchy(self, stretch: Any) -> np.ndarray:
        return self.cauchy(stretch, "uniaxial")

    def uniaxial_nominal(self, stretch: Any) -> np.ndarray:
        return self.nominal(stretch, "uniaxial")

    def equibiaxial_cauchy(self, stretch: Any) -> np.ndarray:
        return self.cauchy(stretch, "equibiaxial")

    def equibiaxial_nominal(self, stretch: Any) -> np.ndarray:
        return self.nominal(stretch, "equibiaxial")

    def planar_cauchy(self, stretch: Any) -> np.ndarray:
        return self.cauchy(stretch, "planar")

    def planar_nominal(self, stretch: Any) -> np.ndarray:
        return self.nominal(stretch, "planar")


def _stretches(lam: np.ndarray, mode: str):
    if mode == "uniaxial":
        lateral = lam**-0.5
        return lam, lateral, lateral
    if mode == "equibiaxial":
        return lam, lam, lam**-2.0
    return lam, np.ones_like(lam), 1.0 / lam


class _InvariantModel(HyperelasticModel):
    """Models written in I1, I2: ``l_i dW/dl_i = 2 (W1 l_i^2 - W2 l_i^-2)`` (+ const)."""

    def _w(self, x1, x2):  # pragma: no cover - overridden
        raise NotImplementedError

    def _dw(self, x1, x2):  # pragma: no cover - overridden
        raise NotImplementedError

    def _energy(self, l1, l2, l3):
        i1 = l1**2 + l2**2 + l3**2
        i2 = (l1 * l2) ** 2 + (l2 * l3) ** 2 + (l3 * l1) ** 2
        return self._w(i1 - 3.0, i2 - 3.0)

    def _principal(self, l1, l2, l3):
        i1 = l1**2 + l2**2 + l3**2
        i2 = (l1 * l2) ** 2 + (l2 * l3) ** 2 + (l3 * l1) ** 2
        w1, w2 = self._dw(i1 - 3.0, i2 - 3.0)
        return tuple(2.0 * (w1 * li**2 - w2 * li**-2.0) for li in (l1, l2, l3))


def _positive(name: str, value: float) -> None:
    finite_number(name, value, above=0.0)


def _finite(**coefficients: float) -> None:
    """Every coefficient a finite number (a fit's higher terms may be negative or zero)."""
    for name, value in coefficients.items():
        finite_number(name, value)


@dataclass(frozen=True)
class NeoHookean(_InvariantModel):
    """Neo-Hookean solid, ``W = mu/2 (I1 - 3)``; ``mu`` in Pa."""

    mu: float
    max_strain: float | None = None
    source: str = ""
    name: str = field(default="neo-hookean", init=False)

    def __post_init__(self) -> None:
        _positive("mu", self.mu)

    @property
    def shear_modulus_pa(self) -> float:
        return self.mu

    def _w(self, x1, x2):
        return 0.5 * self.mu * x1

    def _dw(self, x1, x2):
        return 0.5 * self.mu + 0.0 * x1, 0.0 * x1


@dataclass(frozen=True)
class MooneyRivlin(_InvariantModel):
    """Mooney-Rivlin solid, ``W = C10 (I1 - 3) + C01 (I2 - 3)``; coefficients in Pa."""

    c10: float
    c01: float
    max_strain: float | None = None
    source: str = ""
    name: str = field(default="mooney-rivlin", init=False)

    def __post_init__(self) -> None:
        _finite(C10=self.c10, C01=self.c01)
        _positive("C10 + C01", self.c10 + self.c01)

    @property
    def shear_modulus_pa(self) -> float:
        return 2.0 * (self.c10 + self.c01)

    def _w(self, x1, x2):
        return self.c10 * x1 + self.c01 * x2

    def _dw(self, x1, x2):
        return self.c10 + 0.0 * x1, self.c01 + 0.0 * x1


@dataclass(frozen=True)
class Yeoh(_InvariantModel):
    """Yeoh solid, ``W = C10 x + C20 x^2 + C30 x^3`` with ``x = I1 - 3``; coefficients in Pa."""

    c10: float
    c20: float = 0.0
    c30: float = 0.0
    max_strain: float | None = None
    source: str = ""
    name: str = field(default="yeoh", init=False)

    def __post_init__(self) -> None:
        _finite(C10=self.c10, C20=self.c20, C30=self.c30)
        _positive("C10", self.c10)

    @property
    def shear_modulus_pa(self) -> float:
        return 2.0 * self.c10

    def _w(self, x1, x2):
        return x1 * (self.c10 + x1 * (self.c20 + x1 * self.c30))

    def _dw(self, x1, x2):
        return self.c10 + x1 * (2.0 * self.c20 + 3.0 * self.c30 * x1), 0.0 * x1


@dataclass(frozen=True)
class Ogden(HyperelasticModel):
    """Ogden solid, ``W = sum mu_p/alpha_p (l1^a_p + l2^a_p + l3^a_p - 3)``; ``mu_p`` in Pa."""

    mu: tuple[float, ...]
    alpha: tuple[float, ...]
    max_strain: float | None = None
    source: str = ""
    name: str = field(default="ogden", init=False)

    def __post_init__(self) -> None:
        if len(self.mu) != len(self.alpha) or not self.mu:
            raise ValidationError(
                f"Ogden needs as many mu_p as alpha_p (got {len(self.mu)} and {len(self.alpha)})",
                parameter="alpha",
            )
        _finite(**{f"mu_{i + 1}": m for i, m in enumerate(self.mu)})
        _finite(**{f"alpha_{i + 1}": a for i, a in enumerate(self.alpha)})
        if any(a == 0 for a in self.alpha):
            raise ValidationError("Ogden alpha_p must be non-zero", parameter="alpha")
        _positive("sum(mu_p alpha_p)/2", self.shear_modulus_pa)

    @property
    def shear_modulus_pa(self) -> float:
        return 0.5 * sum(m * a for m, a in zip(self.mu, self.alpha, strict=True))

    def _energy(self, l1, l2, l3):
        return sum(
            m / a * (l1**a + l2**a + l3**a - 3.0) for m, a in zip(self.mu, self.alpha, strict=True)
        )

    def _principal(self, l1, l2, l3):
        pairs = list(zip(self.mu, self.alpha, strict=True))
        return tuple(sum(m * li**a for m, a in pairs) for li in (l1, l2, l3))


def model_from_fit(fit: HyperelasticFit) -> HyperelasticModel:
    """The model object for one database fit (coefficients copied, validity range kept)."""
    c: Mapping[str, float] = fit.coefficients
    common = {"max_strain": fit.max_strain, "source": fit.source}
    if fit.model == "neo-hookean":
        return NeoHookean(c["mu"], **common)
    if fit.model == "mooney-rivlin":
        return MooneyRivlin(c["C10"], c["C01"], **common)
    if fit.model == "yeoh":
        return Yeoh(c["C10"], c.get("C20", 0.0), c.get("C30", 0.0), **common)
    n = len(c) // 2
    return Ogden(
        tuple(c[f"mu{i}"] for i in range(1, n + 1)),
        tuple(c[f"alpha{i}"] for i in range(1, n + 1)),
        **common,
    )


def _material(material: str | Material) -> Material:
    return material if isinstance(material, Material) else get_material(material)


def model_for(material: str | Material, model: str | None = None) -> HyperelasticModel:
    """The best available fit of ``material`` (Yeoh > Ogden > Mooney-Rivlin > neo-Hookean).

    ``model`` asks for one fit by name; an unknown or missing fit raises ValidationError.
    """
    mat = _material(material)
    if model is not None:
        return model_from_fit(mat.fit(model))
    for name in PREFERENCE:
        if name in mat.fit_models:
            return model_from_fit(mat.fit(name))
    raise ValidationError(
        f"material '{mat.key}' has no hyperelastic fit; it cannot be analysed as a rubber",
        parameter="material",
        value=mat.key,
        hint="`fabkit materials list` shows which materials have fits",
    )


# --------------------------------------------------------------------------------------------
# STRAINLOOKUP


@dataclass(frozen=True)
class StrainLookup:
    """STRAINLOOKUP() of Algorithm 3.1: stress -> engineering strain, monotone and vectorised.

    The forward curve ``stress(stretch)`` of ``model`` in deformation ``mode`` (``measure``
    ``cauchy`` or ``nominal``) is tabulated on ``points`` stretches from 1 up to the first of:

    - rupture: the engineering strain reaches ``elongation_at_break``, or the nominal stress
      reaches ``tensile_strength_pa`` (both are uniaxial data-sheet values; in other modes they
      act as maximum-principal strain and nominal stress criteria);
    - a limit point: the stress stops rising (e.g. a Yeoh fit with negative C30).

    Only the strictly rising part is kept, so the inverse is single valued; stresses above its
    top (``top_stress_pa``) are flagged with ``top_reason`` ``"rupture"`` or ``"instability"``.
    Strains beyond the fit's ``max_strain`` are extrapolations (see :meth:`extrapolated`).
    """

    model: HyperelasticModel
    mode: str = "planar"
    measure: str = "cauchy"
    tensile_strength_pa: float | None = None
    elongation_at_break: float | None = None
    points: int = LOOKUP_POINTS
    material: str | None = None

    def __post_init__(self) -> None:
        _check_mode(self.mode)
        if self.measure not in MEASURES:
            raise ValidationError(
                f"measure = {self.measure!r}: must be one of {', '.join(MEASURES)}",
                parameter="measure",
                value=self.measure,
            )
        if self.tensile_strength_pa is None and self.elongation_at_break is None:
            who = self.material or "the model"
            raise ValidationError(
                f"{who}: a strain lookup needs a rupture limit (tensile_strength_pa or "
                "elongation_at_break); neither is known",
                parameter=f"{self.material}.tensile_strength_pa" if self.material else "rupture",
                hint="pass tensile_strength_pa= or elongation_at_break= to StrainLookup",
            )
        for name in ("tensile_strength_pa", "elongation_at_break"):
            value = getattr(self, name)
            if value is not None:
                _finite(**{name: value})
                _positive(name, value)
        whole_number("points", self.points, 100)  # the table's resolution

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        top = SEARCH_STRETCH if self.elongation_at_break is None else 1 + self.elongation_at_break
        lam = np.linspace(1.0, top, self.points)
        stress = self.model.stress(lam, self.mode, self.measure)
        reason = "rupture"
        keep = lam.size
        if self.tensile_strength_pa is not None:
            over = np.nonzero(self.model.nominal(lam, self.mode) > self.tensile_strength_pa)[0]
            if over.size:
                keep = int(over[0])
        falling = np.nonzero(np.diff(stress[:keep]) <= 0)[0]
        if falling.size:
            keep, reason = int(falling[0]) + 1, "instability"
        if keep < 2:
            name = self.material or self.model.name
            if reason == "rupture" and self.tensile_strength_pa is not None:
                raise ValidationError(
                    f"{name}: tensile_strength_pa = {self.tensile_strength_pa:g} is passed at "
                    f"the first step of the table (stretch {lam[1]:.4g}): no strain lookup is "
                    "possible below it",
                    parameter="tensile_strength_pa",
                    value=self.tensile_strength_pa,
                )
            raise SolverError(
                f"{name}: the {self.mode} stress curve does not rise from the undeformed state; "
                "no strain lookup is possible"
            )
        lam, stress = lam[:keep], stress[:keep]
        slope = np.gradient(stress, lam)
        return lam, stress, slope, reason

    @property
    def stretch_table(self) -> np.ndarray:
        return self._table[0]

    @property
    def stress_table(self) -> np.ndarray:
        return self._table[1]

    @property
    def top_stress_pa(self) -> float:
        """The largest stress on the rising branch below rupture, Pa."""
        return float(self._table[1][-1])

    @property
    def top_stretch(self) -> float:
        return float(self._table[0][-1])

    @property
    def top_reason(self) -> str:
        """Why the table ends: ``"rupture"`` or ``"instability"`` (the curve stops rising)."""
        return self._table[3]

    @property
    def is_monotone(self) -> bool:
        return bool(np.all(np.diff(self._table[1]) > 0))

    def _stress_array(self, stress: Any) -> np.ndarray:
        s = np.asarray(stress, dtype=float)
        if np.any(np.isnan(s)) or np.any(s < 0):
            bad = s[np.isnan(s) | (s < 0)].ravel()[0]
            raise ValidationError(
                f"stress = {bad} Pa: the lookup covers tension, stress >= 0",
                parameter="stress",
                value=float(bad),
            )
        return s

    def exceeds(self, stress: Any) -> np.ndarray:
        """True where ``stress`` is above the rising branch (see ``top_reason``)."""
        return self._stress_array(stress) > self.top_stress_pa

    def strain(self, stress: Any) -> np.ndarray:
        """Engineering strain at ``stress`` (Pa); NaN above ``top_stress_pa``. Vectorised."""
        s = self._stress_array(stress)
        lam, table = self._table[0], self._table[1]
        out = np.interp(s, table, lam) - 1.0
        return np.where(s > table[-1], np.nan, out)

    def __call__(self, stress: Any) -> np.ndarray:
        """Engineering strain at ``stress``; raises SolverError above the rising branch."""
        s = self._stress_array(stress)
        if np.any(s > self.top_stress_pa):
            worst = float(np.max(s))
            what = "rupture" if self.top_reason == "rupture" else "a limit point (instability)"
            raise SolverError(
                f"{self.material or self.model.name}: {self.measure} {self.mode} stress "
                f"{worst:.4g} Pa is beyond {what} at {self.top_stress_pa:.4g} Pa "
                f"(strain {self.top_stretch - 1:.3g})"
            )
        return self.strain(s)

    def stress_at(self, strain: Any) -> np.ndarray:
        """The forward curve: stress (Pa) at engineering ``strain`` (no range check)."""
        return self.model.stress(1.0 + np.asarray(strain, dtype=float), self.mode, self.measure)

    def slope(self, stretch: Any) -> np.ndarray:
        """``d stress / d stretch`` (Pa) on the table, interpolated; vectorised."""
        lam, _, slope, _ = self._table
        return np.interp(np.asarray(stretch, dtype=float), lam, slope)

    def extrapolated(self, strain: Any) -> np.ndarray:
        """True where ``strain`` lies beyond the data the fit was made on (``max_strain``)."""
        e = np.asarray(strain, dtype=float)
        if self.model.max_strain is None:
            return np.zeros(e.shape, dtype=bool)
        return e > self.model.max_strain


def strain_lookup(
    material: str | Material,
    model: str | None = None,
    *,
    mode: str = "planar",
    measure: str = "cauchy",
    points: int = LOOKUP_POINTS,
) -> StrainLookup:
    """STRAINLOOKUP of ``material``'s best (or named) fit, with its data-sheet rupture limits."""
    mat = _material(material)
    return StrainLookup(
        model_for(mat, model),
        mode=mode,
        measure=measure,
        tensile_strength_pa=mat.tensile_strength_pa,
        elongation_at_break=mat.elongation_at_break,
        points=points,
        material=mat.key,
    )


# --------------------------------------------------------------------------------------------
# plot

# stretch range of the plot when the material gives no elongation at break (strain 0-300 %)
PLOT_STRETCH = 4.0


def fits_plot_png(material: str | Material, *, dpi: int = 110) -> bytes:
    """Uniaxial nominal stress vs stretch of every fit of ``material``, PNG bytes.

    Each fit is solid inside its data range (``max_strain``) and dashed beyond it; the
    tensile strength and the elongation at break are marked when known.
    """
    mat = _material(material)
    if not mat.hyperelastic:
        raise ValidationError(
            f"material '{mat.key}' has no hyperelastic fits to plot",
            parameter="material",
            value=mat.key,
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    top = PLOT_STRETCH if mat.elongation_at_break is None else 1.0 + mat.elongation_at_break
    lam = np.linspace(1.0, top, 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=dpi)
    for index, fit in enumerate(mat.hyperelastic):
        m = model_from_fit(fit)
        stress = m.uniaxial_nominal(lam) / 1e6
        color = f"C{index}"
        inside = lam <= (1.0 + fit.max_strain if fit.max_strain is not None else top)
        label = f"{fit.model} (E0 = {m.youngs_modulus_pa / 1e3:.3g} kPa)"
        ax.plot(lam[inside], stress[inside], color=color, label=label)
        if not np.all(inside):
            ax.plot(lam[~inside], stress[~inside], color=color, linestyle="--")
    if mat.tensile_strength_pa is not None:
        ts = mat.tensile_strength_pa / 1e6
        ax.axhline(ts, color="k", linestyle=":", label=f"tensile strength {ts:.3g} MPa")
    if mat.elongation_at_break is not None:
        ax.axvline(top, color="0.5", linestyle=":", label=f"break at stretch {top:.3g}")
    ax.set_xlabel("stretch (-)")
    ax.set_ylabel("uniaxial nominal stress (MPa)")
    ax.set_title(f"{mat.name}: hyperelastic fits (dashed: beyond the fitted data)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
