"""The hand's proprioception: bend- and force-sensor readings to curvature and contact
(thesis 3.6.2.3-3.6.2.4, Fig. 3-23).

Each finger carries a resistive bend sensor under its constraint layer and a resistive force
sensor at its tip (range 4.5 N, behind a metal plate so bending does not load it). The thesis
characterises the bend sensor by plotting sensor values against the finger's bend diameter
(Fig. 3-23a; curvature ``kappa = 2 / D``) and notes that "the relative change in resistance
increases as the curvature of the sensor increases", i.e. the curve is monotone and steeper at
small diameters.

Here a calibration is a polynomial least-squares fit ``reading = p(x)`` over the calibrated
range of ``x`` (curvature for the bend sensor, force for the force sensor), with a report
(residuals, R^2, the condition number of the scaled Vandermonde matrix) and a check that the
polynomial is strictly monotone on the range, so that its inverse ``x = p^-1(reading)`` exists.
The inverse is evaluated by interpolation on a dense monotone table followed by Newton steps.
Readings outside the calibrated range are clipped to it and flagged. Contact is a force above
``on_N``; it ends once the force falls below ``off_N`` (hysteresis, so noise at the threshold
does not chatter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fabkit.errors import ValidationError

__all__ = [
    "FORCE_RANGE_N",
    "BendSensor",
    "CalibrationCurve",
    "ContactDetector",
    "FitReport",
    "ForceSensor",
    "diameter_to_curvature",
    "fit_curve",
]

#: Force sensor range (thesis 3.6.2.3: "The force sensor has a range of 4.5 N").
FORCE_RANGE_N = 4.5
#: Samples of the dense inverse table; with 3 Newton steps the inverse is exact to round-off.
INVERSE_TABLE = 1025
NEWTON_STEPS = 3
#: Highest polynomial degree accepted: a calibration curve of a resistive sensor is smooth;
#: higher degrees only fit noise.
MAX_DEGREE = 5


def diameter_to_curvature(diameter_m) -> np.ndarray:
    """Curvature [1/m] of a constant-curvature bend of diameter ``D`` [m]: ``2 / D``."""
    d = np.asarray(diameter_m, float)
    if np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise ValidationError(
            "diameter must be finite and > 0 (m)", parameter="diameter_m", value=d.tolist()
        )
    return 2.0 / d


@dataclass(frozen=True)
class FitReport:
    """How well a calibration fits its data."""

    degree: int
    points: int
    rms_residual: float
    max_residual: float
    r_squared: float
    condition: float
    monotone: str  # "increasing" or "decreasing"

    def as_dict(self) -> dict:
        return dict(vars(self))


@dataclass(frozen=True, eq=False)
class CalibrationCurve:
    """``reading = p(x)`` on ``[x_min, x_max]``; ``coefficients`` highest power first."""

    name: str
    coefficients: tuple[float, ...]
    x_min: float
    x_max: float
    report: FitReport
    _table: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        x = np.linspace(self.x_min, self.x_max, INVERSE_TABLE)
        y = np.polyval(self.coefficients, x)
        if y[-1] < y[0]:
            x, y = x[::-1], y[::-1]
        object.__setattr__(self, "_table", (y, x))

    @property
    def reading_range(self) -> tuple[float, float]:
        y = self._table[0]
        return float(y[0]), float(y[-1])

    def reading(self, x) -> np.ndarray:
        """Forward map ``p(x)``."""
        return np.polyval(self.coefficients, np.asarray(x, float))

    def inverse(self, reading) -> tuple[np.ndarray, np.ndarray]:
        """``(x, in_range)`` for readings: ``x`` clipped to the calibrated range where a
        reading lies outside it (``in_range`` False there); NaN readings give NaN."""
        r = np.asarray(reading, float)
        lo, hi = self.reading_range
        in_range = (r >= lo) & (r <= hi)
        rc = np.clip(r, lo, hi)
        ys, xs = self._table
        x = np.interp(rc, ys, xs)
        deriv = np.polyder(np.asarray(self.coefficients))
        for _ in range(NEWTON_STEPS):
            slope = np.polyval(deriv, x)
            step = np.where(slope != 0, (np.polyval(self.coefficients, x) - rc) / slope, 0.0)
            x = np.clip(x - step, self.x_min, self.x_max)
        x = np.where(np.isnan(r), np.nan, x)
        return x, in_range & ~np.isnan(r)


def fit_curve(
    x: Sequence[float], reading: Sequence[float], degree: int = 2, *, name: str = "sensor"
) -> CalibrationCurve:
    """Least-squares polynomial ``reading = p(x)`` of ``degree`` over the data's ``x`` range.

    Raises ``ValidationError`` for too few or non-finite points, or when the fitted polynomial
    is not strictly monotone on the range (then no inverse exists: take more data or a lower
    degree).
    """
    xs, ys = np.asarray(x, float).ravel(), np.asarray(reading, float).ravel()
    if isinstance(degree, bool) or not isinstance(degree, int) or not 1 <= degree <= MAX_DEGREE:
        raise ValidationError(
            f"{name}.degree = {degree!r}: must be an integer in 1..{MAX_DEGREE}",
            parameter=f"{name}.degree",
            value=degree,
        )
    if xs.shape != ys.shape:
        raise ValidationError(
            f"{name}: {xs.size} x values for {ys.size} readings", parameter=f"{name}.points"
        )
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise ValidationError(
            f"{name}: calibration data must be finite", parameter=f"{name}.points"
        )
    if np.unique(xs).size < degree + 2:
        raise ValidationError(
            f"{name}: {np.unique(xs).size} distinct points cannot fit and check a degree-{degree} "
            f"curve; need at least {degree + 2}",
            parameter=f"{name}.points",
            value=int(np.unique(xs).size),
        )
    lo, hi = float(xs.min()), float(xs.max())
    # fit on x scaled to [-1, 1] for conditioning, then expand back to powers of x
    mid, half = (hi + lo) / 2.0, (hi - lo) / 2.0
    u = (xs - mid) / half
    vander = np.vander(u, degree + 1)
    coef_u, *_ = np.linalg.lstsq(vander, ys, rcond=None)
    poly = np.poly1d(coef_u)(np.poly1d([1.0 / half, -mid / half]))
    coefficients = tuple(float(c) for c in np.atleast_1d(poly.coeffs))
    resid = ys - np.polyval(coefficients, xs)
    ss_tot = float(np.sum((ys - ys.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else float("nan")
    grid = np.linspace(lo, hi, INVERSE_TABLE)
    slope = np.polyval(np.polyder(np.asarray(coefficients)), grid)
    if np.all(slope > 0):
        monotone = "increasing"
    elif np.all(slope < 0):
        monotone = "decreasing"
    else:
        turn = float(grid[np.argmax(np.sign(slope) != np.sign(slope[0]))])
        raise ValidationError(
            f"{name}: the degree-{degree} fit is not monotone on {lo:g}..{hi:g} (its slope "
            f"changes sign near {turn:g}), so readings cannot be inverted",
            parameter=f"{name}.degree",
            value=degree,
            hint="lower the degree or add calibration points",
        )
    report = FitReport(
        degree,
        int(xs.size),
        float(np.sqrt(np.mean(resid**2))),
        float(np.max(np.abs(resid))),
        r2,
        float(np.linalg.cond(vander)),
        monotone,
    )
    return CalibrationCurve(name, coefficients, lo, hi, report)


@dataclass(frozen=True)
class BendSensor:
    """A finger's bend sensor: reading -> curvature [1/m] through ``curve`` (Fig. 3-23a)."""

    curve: CalibrationCurve

    @classmethod
    def from_diameters(
        cls, diameters_m, readings, degree: int = 2, name: str = "bend"
    ) -> BendSensor:
        """Calibrate from the thesis' form of data: bend diameters and sensor values."""
        return cls(fit_curve(diameter_to_curvature(diameters_m), readings, degree, name=name))

    def curvature(self, reading) -> tuple[np.ndarray, np.ndarray]:
        """``(kappa [1/m], in_range)``."""
        return self.curve.inverse(reading)


@dataclass
class ContactDetector:
    """Contact with hysteresis: on above ``on_N``, off below ``off_N``."""

    on_N: float = 0.2
    off_N: float = 0.1
    state: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.on_N) and math.isfinite(self.off_N)):
            raise ValidationError("contact thresholds must be finite", parameter="contact.on_N")
        if not 0 <= self.off_N < self.on_N <= FORCE_RANGE_N:
            raise ValidationError(
                f"contact.off_N = {self.off_N}, on_N = {self.on_N}: need 0 <= off_N < on_N <= "
                f"{FORCE_RANGE_N} N (the sensor's range, 3.6.2.3)",
                parameter="contact.on_N",
                value=self.on_N,
            )

    def update(self, force_N: float) -> bool:
        if not math.isfinite(force_N):
            return self.state  # a bad sample changes nothing
        if self.state and force_N < self.off_N:
            self.state = False
        elif not self.state and force_N > self.on_N:
            self.state = True
        return self.state


@dataclass
class ForceSensor:
    """A fingertip force sensor: reading -> force [N] through ``curve`` (a fit of readings
    against known loads), and contact through ``detector``."""

    curve: CalibrationCurve
    detector: ContactDetector = field(default_factory=ContactDetector)

    def force(self, reading) -> tuple[np.ndarray, np.ndarray]:
        """``(force [N], in_range)``; forces below zero are clipped to the range's start."""
        return self.curve.inverse(reading)

    def contact(self, readings) -> np.ndarray:
        """Contact state after each reading of a sequence (the detector keeps its state)."""
        forces, _ = self.force(np.atleast_1d(np.asarray(readings, float)))
        return np.array([self.detector.update(float(f)) for f in forces], dtype=bool)
