"""Crowd-navigation metrics of one closed-loop run (run.json ``metrics``).

The common core of CrowdNav, HuNavSim, SocNavBench and arena-bench, computed after the run
from arrays the loop records once per control period (:class:`MetricsRecorder`), so the
per-period cost is a few list appends. :func:`compute_metrics` is the pure function; its
docstring defines every metric.

What is recorded: rows ``0 .. N-1`` are the states at the start of the N control periods
(time, true base pose x, y, yaw, the measured twist v, w from the wheel encoders, every
actor's x, y); row ``N`` is the state the run ended in (after the contact, for a
collision). Period ``k`` lasts ``t[k+1] - t[k]`` (the last one may be shorter than the
control period, or empty when the run ended at a period's start). Actors are people:
discs of their radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import ConfigError
from .kernels import njit

#: The run.json ``metrics`` keys, in the contract's order (DESIGN.md section 3).
METRIC_NAMES = ("success", "collision", "timeout", "time_to_goal_s", "travelled_m", "plan_length_m", "spl",
                "min_person_distance_m", "mean_person_distance_m", "intimate_space_time_fraction",
                "personal_space_time_fraction", "robot_on_person_collisions", "person_on_robot_collisions",
                "time_not_moving_s", "jerk_linear_mean", "jerk_angular_mean")
INTIMATE_SPACE_M = 0.45     # Hall's proxemic zones, as the crowd-navigation benchmarks use them
PERSONAL_SPACE_M = 1.2


@dataclass(frozen=True)
class MetricsParams:
    """Thresholds of the metrics: the proxemic zone limits (m, from the person's disc to the
    robot's footprint) and the speeds below which the robot counts as not moving."""

    intimate_space_m: float = INTIMATE_SPACE_M
    personal_space_m: float = PERSONAL_SPACE_M
    not_moving_linear_mps: float = 0.01
    not_moving_angular_radps: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"{f.name} = {v!r} is out of range: a finite number > 0")
        if self.personal_space_m <= self.intimate_space_m:
            raise ConfigError(f"personal_space_m = {self.personal_space_m!r} is out of range: it must exceed "
                              f"intimate_space_m ({self.intimate_space_m!r})")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "MetricsParams":
        """The keys of ``values`` this class knows; ``ConfigError`` naming the key, value and range."""
        names = {f.name for f in fields(cls)}
        try:
            return cls(**{k: v for k, v in values.items() if k in names})
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None


def polyline_length(xy: np.ndarray) -> float:
    """Length (m) of the polyline through the rows of ``xy``, summed in order."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return float(math.fsum(np.hypot(*np.diff(xy, axis=0).T).tolist())) if len(xy) > 1 else 0.0


def footprint_distances(footprint, pose: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) from each point to the footprint polygon placed at each pose, 0 inside it,
    and the nearest polygon point (world frame; the point itself inside).

    ``footprint`` (E, 2) in the base frame (any simple polygon, vertices in order);
    ``pose`` (N, 3); ``points`` (N, A, 2): (N, A) distances and (N, A, 2) points.
    """
    poly = np.ascontiguousarray(footprint, dtype=np.float64).reshape(-1, 2)
    pose = np.ascontiguousarray(pose, dtype=np.float64).reshape(-1, 3)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(len(pose), -1, 2)
    dist = np.empty(pts.shape[:2])
    near = np.empty(pts.shape)
    _polygon_distances(poly, pose, pts, dist, near)
    return dist, near


@njit(cache=True)
def _polygon_distances(poly, pose, pts, dist, near):
    """Fill ``dist`` and ``near`` (see :func:`footprint_distances`): each point is moved into
    its pose's base frame and measured against every edge; inside by the even-odd rule."""
    n_edges = poly.shape[0]
    for i in range(pts.shape[0]):
        c, s = math.cos(pose[i, 2]), math.sin(pose[i, 2])
        for j in range(pts.shape[1]):
            rx, ry = pts[i, j, 0] - pose[i, 0], pts[i, j, 1] - pose[i, 1]
            px, py = c * rx + s * ry, -s * rx + c * ry
            best, qx, qy, inside = math.inf, 0.0, 0.0, False
            for e in range(n_edges):
                ax, ay = poly[e, 0], poly[e, 1]
                bx, by = poly[(e + 1) % n_edges, 0], poly[(e + 1) % n_edges, 1]
                ex, ey = bx - ax, by - ay
                length2 = ex * ex + ey * ey
                f = ((px - ax) * ex + (py - ay) * ey) / length2 if length2 > 0.0 else 0.0
                f = min(max(f, 0.0), 1.0)
                cx, cy = ax + f * ex, ay + f * ey
                d2 = (px - cx) ** 2 + (py - cy) ** 2
                if d2 < best:
                    best, qx, qy = d2, cx, cy
                if (ay > py) != (by > py) and px < ax + (py - ay) * ex / ey:
                    inside = not inside
            if inside:
                dist[i, j], qx, qy = 0.0, px, py
            else:
                dist[i, j] = math.sqrt(best)
            near[i, j, 0] = pose[i, 0] + c * qx - s * qy
            near[i, j, 1] = pose[i, 1] + s * qx + c * qy


def actor_velocities(t: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Per row and actor, the velocity (m/s) over the time since the last earlier row (backward
    difference; row 0: the forward difference to the next later row; 0 with one row).

    ``t`` (R,), ``xy`` (R, A, 2). Rows at the same time as the one before (a run that ends at
    a period's start records that state twice) take the difference to the last earlier one.
    """
    t = np.asarray(t, dtype=np.float64)
    xy = np.asarray(xy, dtype=np.float64)
    out = np.zeros_like(xy)
    i = np.arange(len(t))
    prev = np.searchsorted(t, t, side="left") - 1            # last row at an earlier time
    later = np.minimum(np.searchsorted(t, t, side="right"), len(t) - 1)   # first row at a later time
    a, b = np.where(prev >= 0, prev, i), np.where(prev >= 0, i, later)
    dt = t[b] - t[a]
    ok = dt > 0
    out[ok] = (xy[b[ok]] - xy[a[ok]]) / dt[ok, None, None]
    return out


def contact_is_robot_on_person(robot_pose, twist, contact_point, person_xy, person_velocity) -> bool:
    """Blame at a robot-person contact: robot-on-person when the robot's velocity component
    toward the person exceeds the person's velocity component toward the robot (ties and
    the rest: person-on-robot).

    "Toward" is along u, the unit vector from the contact point (the footprint point nearest
    the person's centre) to the person's centre (from the robot's centre when the centre
    lies on or inside the footprint). The robot's velocity is that of the contact point as a
    point of the rigid base: ``v (cos yaw, sin yaw) + w x (contact - base)``; the person's is
    its own: robot-on-person iff ``v_point . u > v_person . (-u)``.
    """
    x, y, yaw = (float(a) for a in robot_pose)
    v, w = (float(a) for a in twist)
    qx, qy = (float(a) for a in contact_point)
    cx, cy = (float(a) for a in person_xy)
    ux, uy = cx - qx, cy - qy
    n = math.hypot(ux, uy)
    if n < 1e-9:
        ux, uy = cx - x, cy - y
        n = math.hypot(ux, uy)
    if n < 1e-12:
        return False
    ux, uy = ux / n, uy / n
    vx = v * math.cos(yaw) - w * (qy - y)
    vy = v * math.sin(yaw) + w * (qx - x)
    robot_toward = vx * ux + vy * uy
    person_toward = -(float(person_velocity[0]) * ux + float(person_velocity[1]) * uy)
    return robot_toward > person_toward


def compute_metrics(t, pose, twist, actor_xy, actor_radius, *, footprint, control_period_s: float, status: str,
                    plan_length_m: float | None, time_to_goal_s: float | None = None, contact_actor: int | None = None,
                    actor_velocity=None, params: MetricsParams = MetricsParams()) -> dict[str, Any]:
    """The run.json ``metrics`` of one run from its recorded rows (module docstring: rows
    ``0 .. N-1`` start the control periods, row ``N`` is the end state). NaN marks "none"
    (null in JSON).

    ``t`` (R,), ``pose`` (R, 3) true base pose, ``twist`` (R, 2) measured (v m/s, w rad/s),
    ``actor_xy`` (R, A, 2), ``actor_radius`` (A,), ``footprint`` (E, 2) the robot polygon in
    the base frame, ``actor_velocity`` (R, A, 2) or None: :func:`actor_velocities`.

    - ``success`` / ``collision`` / ``timeout``: the run's status is arrived / collision /
      timeout (a collision with anything: wall, obstacle or person).
    - ``time_to_goal_s``: ``time_to_goal_s`` as given (the loop: the simulated time at which
      the goal checker accepted the goal) for a success, else NaN.
    - ``travelled_m``: length of the polyline through every row's x, y (the end state included).
    - ``plan_length_m``: the first plan's length (the one planned at the start); NaN without one.
    - ``spl``: success x plan length / max(plan length, travelled) (Anderson et al. 2018);
      1 for a success with both 0; 0 without a plan or success.
    - Person distance, per row: the smallest over the people of (distance from the person's
      centre to the footprint polygon at the row's pose, 0 inside it) - its radius, floored
      at 0; i.e. disc to footprint, not centre to centre. ``min_person_distance_m`` is the
      minimum over every row (the end state included). ``mean_person_distance_m`` and the
      time fractions weigh each period by its duration with the distance at its start (a run
      without elapsed time: its one state). ``intimate_space_time_fraction``: share of the
      time with the nearest person nearer than ``intimate_space_m`` (0.45 m);
      ``personal_space_time_fraction``: from ``intimate_space_m`` up to (not including)
      ``personal_space_m`` (1.2 m). All four NaN when the run has no person.
    - ``robot_on_person_collisions`` / ``person_on_robot_collisions``: 1 when the run ended
      in contact with person ``contact_actor``, split by :func:`contact_is_robot_on_person`
      at the end state (the contact's): the robot's measured twist there, the person's
      velocity there (by default the backward difference of its positions over the last
      period); else 0. The loop ends a run at its first contact, so each is 0 or 1.
    - ``time_not_moving_s``: total duration of the periods starting with
      |v| < ``not_moving_linear_mps`` (0.01 m/s) and |w| < ``not_moving_angular_radps``
      (0.01 rad/s), measured; the whole run, so an arrived run's settle time counts too.
    - ``jerk_linear_mean`` / ``jerk_angular_mean``: mean of |third derivative| of the
      measured v / w over the period rows, by the forward third difference at the control
      period h: ``(x[k+3] - 3 x[k+2] + 3 x[k+1] - x[k]) / h**3`` for k = 0 .. N-4 (the end
      state is left out: it need not lie a whole period after the last row); NaN with fewer
      than four periods.
    """
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    pose = np.asarray(pose, dtype=np.float64).reshape(-1, 3)
    twist = np.asarray(twist, dtype=np.float64).reshape(-1, 2)
    radius = np.asarray(actor_radius, dtype=np.float64).reshape(-1)
    xy = np.asarray(actor_xy, dtype=np.float64).reshape(len(t), len(radius), 2)
    rows = len(t)
    if rows == 0 or len(pose) != rows or len(twist) != rows:
        raise ValueError(f"compute_metrics needs one or more rows of t, pose and twist alike, got "
                         f"{len(t)}, {len(pose)}, {len(twist)}")
    success, collision = status == "arrived", status == "collision"
    dur = np.diff(t)
    period = twist[:-1]
    plan = math.nan if plan_length_m is None else float(plan_length_m)
    travelled = polyline_length(pose[:, :2])
    if success and math.isfinite(plan):
        longest = max(plan, travelled)
        spl = plan / longest if longest > 0 else 1.0
    else:
        spl = 0.0
    still = (np.abs(period[:, 0]) < params.not_moving_linear_mps) & (np.abs(period[:, 1]) < params.not_moving_angular_radps)
    h = float(control_period_s)
    jerk = [float(np.mean(np.abs(np.diff(period[:, i], 3)))) / h ** 3 if len(period) >= 4 else math.nan
            for i in (0, 1)]
    out: dict[str, Any] = {
        "success": success, "collision": collision, "timeout": status == "timeout",
        "time_to_goal_s": (float(t[-1] if time_to_goal_s is None else time_to_goal_s) if success else math.nan),
        "travelled_m": travelled, "plan_length_m": plan, "spl": float(spl),
        "min_person_distance_m": math.nan, "mean_person_distance_m": math.nan,
        "intimate_space_time_fraction": math.nan, "personal_space_time_fraction": math.nan,
        "robot_on_person_collisions": 0, "person_on_robot_collisions": 0,
        "time_not_moving_s": float(math.fsum(dur[still].tolist())),
        "jerk_linear_mean": jerk[0], "jerk_angular_mean": jerk[1],
    }
    if len(radius):
        d, near = footprint_distances(footprint, pose, xy)
        d = np.maximum(d - radius[None, :], 0.0)
        nearest = d.min(axis=1)
        total = float(dur.sum())
        at, weight = (nearest[:-1], dur / total) if total > 0 else (nearest, np.full(rows, 1.0 / rows))
        out["min_person_distance_m"] = float(nearest.min())
        out["mean_person_distance_m"] = float(np.dot(weight, at))
        out["intimate_space_time_fraction"] = float(weight[at < params.intimate_space_m].sum())
        out["personal_space_time_fraction"] = float(
            weight[(at >= params.intimate_space_m) & (at < params.personal_space_m)].sum())
        if collision and contact_actor is not None:
            k = int(contact_actor)
            if actor_velocity is None:   # the backward difference at the end state: from the last earlier row on
                j = max(int(np.searchsorted(t, t[-1], side="left")) - 1, 0)
                vel = actor_velocities(t[j:], xy[j:, k:k + 1])[-1, 0]
            else:
                vel = np.asarray(actor_velocity, np.float64)[-1, k]
            mine = contact_is_robot_on_person(pose[-1], twist[-1], near[-1, k], xy[-1, k], vel)
            out["robot_on_person_collisions" if mine else "person_on_robot_collisions"] = 1
    return {k: out[k] for k in METRIC_NAMES}


class MetricsRecorder:
    """What the loop records per control period for :func:`compute_metrics`: list appends only.

    ``record`` at the start of each period (time, true pose, measured twist, the actors'
    positions or None without actors), ``finish`` once with the end state; ``compute``
    stacks the rows and computes the metrics. Actor positions are an array whose rows
    ``actor_rows`` (default: all, in actor order) hold the actors' x, y in their first two
    columns, so the loop can hand over a plain copy of ``MjData.mocap_pos``.
    """

    def __init__(self, actor_radius: Sequence[float], footprint, control_period_s: float,
                 params: MetricsParams = MetricsParams(), *, actor_rows: Sequence[int] | None = None):
        self.radius = np.asarray(actor_radius, dtype=np.float64).reshape(-1)
        self.actor_rows = np.arange(len(self.radius)) if actor_rows is None else np.asarray(actor_rows, dtype=np.intp)
        self.footprint = np.asarray(footprint, dtype=np.float64)
        self.control_period_s = float(control_period_s)
        self.params = params
        self.rows: list[tuple[float, float, float, float, float, float]] = []
        self.actors: list = []
        self.ended = False

    def record(self, t: float, pose, twist, actor_xy=None) -> None:
        self.rows.append((t, *pose, *twist))
        if len(self.radius):
            self.actors.append(actor_xy)

    def finish(self, t: float, pose, twist, actor_xy=None) -> None:
        """The state the run ended in (recorded once)."""
        if self.ended:
            raise RuntimeError("MetricsRecorder.finish called twice")
        self.record(t, pose, twist, actor_xy)
        self.ended = True

    def table(self) -> np.ndarray:
        """The rows as an (R, 6) array: t, x, y, yaw, v, w."""
        return np.asarray(self.rows, dtype=np.float64).reshape(-1, 6)

    def compute(self, *, status: str, plan_length_m: float | None, time_to_goal_s: float | None = None,
                contact_actor: int | None = None) -> dict[str, Any]:
        tab = self.table()
        xy = (np.asarray(self.actors, dtype=np.float64)[:, self.actor_rows, :2] if len(self.radius)
              else np.zeros((len(tab), 0, 2)))
        return compute_metrics(tab[:, 0], tab[:, 1:4], tab[:, 4:6], xy, self.radius, footprint=self.footprint,
                               control_period_s=self.control_period_s, status=status, plan_length_m=plan_length_m,
                               time_to_goal_s=time_to_goal_s, contact_actor=contact_actor, params=self.params)
