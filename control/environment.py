"""Planar environments for whole-arm planning: boundary points with normals, and goal paths.

JSON format (SI units, metres and radians)::

    {"name": "maze", "base_angle": 1.5708,
     "boundary": {"points": [[x, y], ...], "normals": [[nx, ny], ...]},
     "goals": [{"name": "goal 1", "waypoints": [[x, y, theta], ...]}, ...]}

Normals point from the free space into the wall (the outward normal of the free region), the
ENVNORMAL of Algorithm 5.4.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabkit.errors import SpecError, ValidationError


@dataclass(frozen=True)
class Goal:
    name: str
    waypoints: np.ndarray  # (t, 3)


@dataclass(frozen=True)
class Environment:
    name: str
    points: np.ndarray  # (m, 2)
    normals: np.ndarray  # (m, 2), unit
    goals: tuple[Goal, ...]
    base_angle: float = 0.0
    arm_q_limit: float | None = None  # the file's arm.q_limit_rad, if it names one

    def goal(self, name_or_index: str | int) -> Goal:
        """The goal of this name, or at this index (from 0)."""
        names = ", ".join(g.name for g in self.goals) or "none"
        if isinstance(name_or_index, int):
            if not 0 <= name_or_index < len(self.goals):
                raise ValidationError(
                    f"environment {self.name!r} has {len(self.goals)} goals, no goal at index "
                    f"{name_or_index} (goals: {names})",
                    parameter="goal",
                    value=name_or_index,
                )
            return self.goals[name_or_index]
        for g in self.goals:
            if g.name == name_or_index:
                return g
        # or by the label in its name's brackets ("left" for "goal 2 (left)"), if unique
        labelled = [g for g in self.goals if _label(g.name) == str(name_or_index).strip().lower()]
        if len(labelled) == 1:
            return labelled[0]
        raise ValidationError(
            f"environment {self.name!r} has no goal named {name_or_index!r} (goals: {names})",
            parameter="goal",
            value=name_or_index,
        )

    def signed_clearance(self, xy: np.ndarray, reach: float = 0.03) -> np.ndarray:
        """For each point, the distance along the nearest wall point's normal to the wall
        (positive: in free space; negative: beyond the wall).

        A boundary given as points only describes the space near it: points farther than
        ``reach`` [m] from every wall point, and points beside a wall's end (the nearest wall
        point is not in front of or behind them within the wall's sample spacing), count as
        free (``+inf``).
        """
        xy = np.atleast_2d(xy)
        d = self.points[None, :, :] - xy[:, None, :]
        dist2 = np.einsum("ijk,ijk->ij", d, d)
        idx = np.argmin(dist2, axis=1)
        offset = self.points[idx] - xy
        n = self.normals[idx]
        signed = np.einsum("ij,ij->i", offset, n)
        lateral = np.abs(offset[:, 0] * n[:, 1] - offset[:, 1] * n[:, 0])
        near = dist2[np.arange(len(xy)), idx] <= reach**2
        facing = lateral <= self.spacing
        return np.where(near & (facing | (signed > 0)), signed, np.inf)

    @property
    def spacing(self) -> float:
        """Typical distance between neighbouring wall samples [m]."""
        if len(self.points) < 2:
            return 0.0
        d = np.linalg.norm(self.points[:, None, :] - self.points[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        return float(np.median(d.min(axis=1)))


def load_environment(path: str | Path) -> Environment:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"cannot read environment: {exc.strerror}", path=str(path)) from exc
    except json.JSONDecodeError as exc:
        raise SpecError(f"not valid JSON: {exc.msg}", path=str(path), line=exc.lineno) from exc
    except UnicodeDecodeError as exc:
        raise SpecError(
            f"not UTF-8 text (byte {exc.start}): not a JSON file", path=str(path)
        ) from exc
    return parse_environment(data, source=str(path))


def parse_environment(data: dict, source: str | None = None) -> Environment:
    try:
        pts = np.asarray(data["boundary"]["points"], float)
        nrm = np.asarray(data["boundary"]["normals"], float)
    except (KeyError, TypeError, ValueError) as exc:
        raise SpecError(
            "environment needs boundary.points and boundary.normals (lists of [x, y])", path=source
        ) from exc
    if pts.ndim != 2 or pts.shape[1] != 2 or nrm.shape != pts.shape or len(pts) == 0:
        raise SpecError(
            f"boundary points {pts.shape} and normals {nrm.shape} must both be (m, 2)", path=source
        )
    lengths = np.linalg.norm(nrm, axis=1)
    if np.any(lengths == 0):
        raise SpecError("boundary normals must be non-zero", path=source)
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(nrm))):
        raise SpecError("boundary points and normals must be finite numbers", path=source)
    goals = []
    raw_goals = data.get("goals", [])
    if not isinstance(raw_goals, list):
        raise SpecError(
            f"goals = {raw_goals!r}: must be a list of {{name, waypoints}} tables", path=source
        )
    for g in raw_goals:
        if not isinstance(g, dict):
            raise SpecError(f"goal {g!r}: must be a table with name and waypoints", path=source)
        try:
            wps = np.asarray(g.get("waypoints", []), float)
        except (TypeError, ValueError):
            wps = np.zeros((0, 0))
        if wps.ndim != 2 or wps.shape[1] != 3 or len(wps) == 0 or not np.all(np.isfinite(wps)):
            raise SpecError(
                f"goal {g.get('name')!r}: waypoints must be a list of [x, y, theta]", path=source
            )
        goals.append(Goal(str(g.get("name", f"goal {len(goals) + 1}")), wps))
    arm = data.get("arm") or {}
    if not isinstance(arm, dict):
        raise SpecError(
            f'arm = {arm!r}: must be a table such as {{"q_limit_rad": 1.0}}', path=source
        )
    q_limit = arm.get("q_limit_rad")
    base_angle = data.get("base_angle", 0.0)
    for key, value in (("base_angle", base_angle), ("arm.q_limit_rad", q_limit)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value)
        ):
            raise SpecError(f"{key} = {value!r}: must be a finite number (rad)", path=source)
    if q_limit is not None and not 0.0 < q_limit <= np.pi:
        raise SpecError(f"arm.q_limit_rad = {q_limit!r}: must be in (0, pi]", path=source)
    return Environment(
        str(data.get("name", "environment")),
        pts,
        nrm / lengths[:, None],
        tuple(goals),
        float(base_angle),
        None if q_limit is None else float(q_limit),
    )


def _label(name: str) -> str | None:
    """The text in a goal name's closing brackets, lower case (``"goal 2 (left)"`` -> ``left``)."""
    match = re.search(r"\(([^()]*)\)\s*$", name)
    return match.group(1).strip().lower() if match else None
