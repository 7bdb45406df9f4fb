"""Marker groups -> segment-end frames -> configuration (Algorithm 5.1, 3.6.9, 7.2.2.1).

The thesis rig tracks "groups of four markers ... placed at the root and the end of each
individual segment", and "the degree of curvature of a segment is evaluated by measuring the
relative rotation between each end of a segment" (3.6.9). Each marker set (one per segment end,
``S0`` .. ``Sn``) holds the plate markers in their defined order; their rigid fit (2D Kabsch in
the arm's plane, :func:`fit_plates`) gives the pose ``[x, y, theta]`` of the segment end on the
neutral axis, and ``fabkit.control.ik`` gives the degrees of curvature (relative rotations), the
arc lengths (Algorithm 5.1) and curvatures. A marker reported at the origin or as NaN is
occluded; a group with fewer than three markers, a fit residual above ``residual_tol_m`` or an
arc length far from the nominal makes the frame unusable: :class:`ConfigurationEstimator` holds
the last good estimate, flags it ``held``, and reports ``timed_out`` once nothing good has
arrived for ``hold_timeout_s`` (the caller then latches the safe state). This module only reads
decoded frames; the NatNet packets and the UDP client that produce them live in ``mocap``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fabkit.errors import FabkitError, ValidationError

from ..ik import configuration_from_frames

__all__ = [
    "HOLD_TIMEOUT_S",
    "LENGTH_TOL",
    "MIN_MARKERS",
    "RESIDUAL_TOL_M",
    "ArmMarkers",
    "ConfigurationEstimator",
    "Estimate",
    "MarkerFrame",
    "arm_to_mocap",
    "fit_plate",
    "fit_plates",
    "mocap_to_arm",
]

log = logging.getLogger(__name__)

#: Fewest markers of a group that still fix its pose with one marker of redundancy.
MIN_MARKERS = 3
#: Largest RMS distance (m) of a group's markers from the fitted plate: the markers are rigid
#: on their plate and OptiTrack reports sub-millimetre marker errors, so 3 mm means a swapped
#: or ghost marker.
RESIDUAL_TOL_M = 3e-3
#: Largest relative deviation of a measured arc length from the nominal one (Algorithm 5.1):
#: the segments are inextensible along the constraint layer, so 25 % means a bad frame.
LENGTH_TOL = 0.25
#: Hold the last good estimate at most this long before reporting a timeout: five frames of
#: the thesis' ~17 ms control period (7.2.2.1), a choice, not a thesis number.
HOLD_TIMEOUT_S = 0.1


class MarkerFrame(Protocol):
    """What the estimator reads of a frame of data (``mocap.FrameOfData`` has it): the frame
    number and the marker sets by name, each ``(k, 3)`` Motive coordinates [m]."""

    @property
    def number(self) -> int: ...

    @property
    def marker_sets(self) -> Mapping[str, np.ndarray]: ...


def mocap_to_arm(points: np.ndarray) -> np.ndarray:
    """Motive's Y-up coordinates ``(..., 3)`` -> the arm's plane ``(..., 2)``.

    The arm moves on a level plane (3.6.9): its x is Motive's x, its y is Motive's -z, so the
    arm's right-handed frame has its normal along Motive's +y (up).
    """
    points = np.asarray(points, float)
    return np.stack([points[..., 0], -points[..., 2]], axis=-1)


def arm_to_mocap(xy: np.ndarray, height: np.ndarray | float) -> np.ndarray:
    """Inverse of :func:`mocap_to_arm` with the height above the plane."""
    xy = np.asarray(xy, float)
    h = np.broadcast_to(np.asarray(height, float), xy.shape[:-1])
    return np.stack([xy[..., 0], h, -xy[..., 1]], axis=-1)


@dataclass(frozen=True)
class ArmMarkers:
    """Where the marker groups sit and what the arm is.

    ``plate`` holds the four markers of one group in the segment-end frame: along the tangent,
    along the normal (both in the arm's plane) and height above it [m]. The default is an
    asymmetric cross on a 24 mm plate, so the fit has no mirror ambiguity (illustrative: the
    thesis gives no plate geometry). ``names`` are the marker-set names, base first.
    """

    lengths: tuple[float, ...]
    plate: tuple[tuple[float, float, float], ...] = (
        (0.012, 0.0, 0.01),
        (-0.012, 0.0, 0.01),
        (0.0, 0.008, 0.01),
        (0.004, -0.010, 0.01),
    )
    names: tuple[str, ...] = ()
    residual_tol_m: float = RESIDUAL_TOL_M
    length_tol: float = LENGTH_TOL
    hold_timeout_s: float = HOLD_TIMEOUT_S

    def __post_init__(self) -> None:
        if len(self.lengths) == 0 or not all(math.isfinite(x) and x > 0 for x in self.lengths):
            raise ValidationError(
                f"mocap.lengths = {self.lengths}: need one positive length (m) per segment",
                parameter="mocap.lengths",
                value=self.lengths,
            )
        plate = np.asarray(self.plate, float)
        if plate.ndim != 2 or plate.shape[1] != 3 or len(plate) < MIN_MARKERS:
            raise ValidationError(
                f"mocap.plate: need at least {MIN_MARKERS} markers as [t, n, h] (m)",
                parameter="mocap.plate",
                value=self.plate,
            )
        if not self.names:
            object.__setattr__(self, "names", tuple(f"S{i}" for i in range(len(self.lengths) + 1)))
        if len(self.names) != len(self.lengths) + 1 or len(set(self.names)) != len(self.names):
            raise ValidationError(
                f"mocap.names = {self.names}: need {len(self.lengths) + 1} distinct marker-set "
                "names, one per segment end (base first)",
                parameter="mocap.names",
                value=self.names,
            )
        for name in ("residual_tol_m", "length_tol", "hold_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValidationError(
                    f"mocap.{name} = {v}: must be positive", parameter=f"mocap.{name}", value=v
                )

    @property
    def n(self) -> int:
        return len(self.lengths)

    def markers_at(self, poses) -> dict[str, np.ndarray]:
        """Motive coordinates of every group for segment-end poses ``(n+1, 3)`` (emulators)."""
        poses = np.asarray(poses, float)
        plate = np.asarray(self.plate, float)
        out = {}
        for name, (x, y, th) in zip(self.names, poses, strict=True):
            c, s = math.cos(th), math.sin(th)
            xy = np.column_stack(
                [x + c * plate[:, 0] - s * plate[:, 1], y + s * plate[:, 0] + c * plate[:, 1]]
            )
            out[name] = arm_to_mocap(xy, plate[:, 2])
        return out


def fit_plates(
    measured: np.ndarray, plate: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2D Kabsch fits of a plate to ``g`` measured groups at once.

    ``measured`` is ``(g, k, 3)`` Motive coordinates in plate order (``plate`` is ``(k, 3)``);
    markers at the origin or non-finite are occluded and get zero weight. Returns the poses
    ``(g, 3)`` ``[x, y, theta]`` of the plate origins in the arm's plane, the RMS residuals
    ``(g,)`` [m] and the visible marker counts ``(g,)``; groups with fewer than two visible
    markers get NaN poses.
    """
    measured = np.asarray(measured, float)
    plate = np.asarray(plate, float)
    seen = np.all(np.isfinite(measured), axis=2) & np.any(measured != 0.0, axis=2)
    w = seen.astype(float)
    counts = w.sum(axis=1)
    safe_n = np.maximum(counts, 1.0)[:, None]
    p = plate[None, :, :2]
    q = mocap_to_arm(np.where(seen[..., None], measured, 0.0))
    pc = (w[..., None] * p).sum(axis=1) / safe_n
    qc = (w[..., None] * q).sum(axis=1) / safe_n
    dp, dq = p - pc[:, None, :], q - qc[:, None, :]
    h = np.einsum("gk,gki,gkj->gij", w, dp, dq)
    theta = np.arctan2(h[:, 0, 1] - h[:, 1, 0], h[:, 0, 0] + h[:, 1, 1])
    c, s = np.cos(theta), np.sin(theta)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (g, 2, 2)
    origin = qc - np.einsum("gij,gj->gi", rot, pc)
    fitted = np.einsum("gij,gkj->gki", rot, np.broadcast_to(p, q.shape)) + origin[:, None, :]
    resid = np.sqrt((w * np.sum((q - fitted) ** 2, axis=2)).sum(axis=1) / safe_n[:, 0])
    poses = np.column_stack([origin, theta])
    poses[counts < 2] = np.nan
    return poses, resid, counts.astype(int)


def fit_plate(measured: np.ndarray, plate: np.ndarray) -> tuple[np.ndarray, float]:
    """One group: ``([x, y, theta], rms residual)``; ``ValueError`` with fewer than
    ``MIN_MARKERS`` visible markers (see :func:`fit_plates`)."""
    measured = np.asarray(measured, float)
    plate = np.asarray(plate, float)
    if measured.shape != plate.shape:
        raise ValueError(f"{len(measured)} markers for a plate of {len(plate)}")
    poses, resid, counts = fit_plates(measured[None], plate)
    if counts[0] < MIN_MARKERS:
        raise ValueError(f"{counts[0]} of {len(plate)} markers visible")
    return poses[0], float(resid[0])


@dataclass(frozen=True, eq=False)
class Estimate:
    """The configuration the controller uses: degrees of curvature ``q`` [rad], curvatures
    ``kappa`` [1/m], lengths [m] and poses ``(n+1, 3)``; ``fresh`` when made from this frame,
    ``held`` when it repeats the last good one, ``age_s`` since that one was measured and
    ``timed_out`` once the hold outlasted ``hold_timeout_s``; ``problem`` says why."""

    q: np.ndarray
    kappa: np.ndarray
    lengths: np.ndarray
    poses: np.ndarray
    fresh: bool
    held: bool
    age_s: float
    timed_out: bool
    frame_number: int
    problem: str = ""


class ConfigurationEstimator:
    """Frames of data -> ``Estimate`` (module docstring), holding the last good one.

    Before the first good frame the estimate is the straight arm, flagged held. Counters:
    ``good``, ``held`` and ``timeouts`` (transitions into the timed-out state).
    """

    def __init__(self, markers: ArmMarkers, *, now: float) -> None:
        self.markers = markers
        n = markers.n
        lengths = np.asarray(markers.lengths, float)
        self._last = Estimate(
            np.zeros(n), np.zeros(n), lengths, np.zeros((n + 1, 3)), False, True, 0.0, False, -1
        )
        self._good_t = float(now)
        self._plate = np.asarray(markers.plate, float)
        self.good = self.held = self.timeouts = 0

    @property
    def last(self) -> Estimate:
        return self._last

    def _measure(self, frame: MarkerFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mk = self.markers
        groups = []
        for name in mk.names:
            group = frame.marker_sets.get(name)
            if group is None:
                raise ValueError(f"marker set {name!r} missing")
            if group.shape != self._plate.shape:
                raise ValueError(f"marker set {name!r} has {len(group)} markers")
            groups.append(group)
        poses, resid, counts = fit_plates(np.stack(groups), self._plate)
        if np.any(counts < MIN_MARKERS):
            i = int(np.argmax(counts < MIN_MARKERS))
            raise ValueError(
                f"marker set {mk.names[i]!r}: {counts[i]} of {len(self._plate)} markers visible"
            )
        if np.any(resid > mk.residual_tol_m):
            i = int(np.argmax(resid))
            raise ValueError(f"marker set {mk.names[i]!r}: fit residual {resid[i] * 1e3:.1f} mm")
        try:
            q, lengths = configuration_from_frames(poses)
        except FabkitError as exc:
            raise ValueError(f"Algorithm 5.1: {exc}") from None
        nominal = np.asarray(mk.lengths, float)
        bad = np.abs(lengths - nominal) > mk.length_tol * nominal
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"segment {i} measures {lengths[i] * 1e3:.1f} mm, nominal {nominal[i] * 1e3:.1f}"
            )
        return q, lengths, poses

    def update(self, frame: MarkerFrame | None, now: float) -> Estimate:
        """The estimate at ``now`` from ``frame`` (``None``: no frame arrived this period)."""
        problem = "no frame"
        if frame is not None:
            try:
                q, lengths, poses = self._measure(frame)
            except ValueError as exc:
                problem = str(exc)
            else:
                self.good += 1
                self._good_t = float(now)
                self._last = Estimate(
                    q, q / lengths, lengths, poses, True, False, 0.0, False, frame.number
                )
                return self._last
        return self._hold(now, problem)

    def _hold(self, now: float, problem: str) -> Estimate:
        self.held += 1
        age = max(float(now) - self._good_t, 0.0)
        timed_out = age > self.markers.hold_timeout_s
        if timed_out and not self._last.timed_out:
            self.timeouts += 1
            log.warning("mocap: no good frame for %.3f s (%s)", age, problem)
        last = self._last
        self._last = Estimate(
            last.q,
            last.kappa,
            last.lengths,
            last.poses,
            False,
            True,
            age,
            timed_out,
            last.frame_number,
            problem,
        )
        return self._last
