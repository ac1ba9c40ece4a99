"""People who react: social-force and ORCA pedestrians for the closed loop.

An actor's ``behavior`` (scenario YAML, DESIGN.md section 3) chooses how it moves:

* ``waypoints``: :class:`gpp_sim.world.obstacles.ActorDriver`, unchanged (it never steers);
* ``social_force``: Helbing & Molnar (1995) with the person-person interaction of Moussaid
  et al. (2009: relative velocity and angle, ``lambda_importance``, ``gamma``, ``n``,
  ``n_prime``) and the group forces of Moussaid et al. (2010: gaze, coherence, repulsion),
  with the defaults pysocialforce ships (its ``default.toml``);
* ``orca``: van den Berg et al.'s optimal reciprocal collision avoidance as RVO2 computes it
  (truncated velocity obstacles, half-planes with a reciprocal share, the 2-D linear program
  and its fallback when infeasible), with the values of RVO2's examples.

People move in fixed sub-steps inside each control period (``time_step``, default 0.05 s: the
period is cut into ``ceil(period / time_step)`` equal steps) from the robot's pose and velocity
at the period's start (extrapolated at that velocity); positions inside a period are linear
between its two ends, so no one moves faster than the model's cap (``max_speed_multiplier``
x ``speed``, the loop's actor reach uses it). Walls, unknown space and the scenario's
obstacles form one solid grid; its distance transform answers the nearest-solid queries of
both models, and a step that would bring a person's disc into a solid cell slides along it
(its inward part removed) or is not taken, so nobody walks through a wall. Symmetric
encounters are broken as RVO2's examples do: each preferred velocity gets a seeded random
offset of at most ``perturbation`` each sub-step, so runs stay deterministic per seed. RVO2's
examples use 1e-4 on a 200 m circle; at the scale of people (8 on a 6 m circle) that leaves the
symmetric swap jammed, so the default is 0.01 m/s (1 % of a walking speed), which resolves it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..kernels import njit

BEHAVIORS = ("waypoints", "social_force", "orca")
MAX_SPEED = 3.0          # m/s: faster than a running person is a typo


def _field_error(source: str, name: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"{source}: '{name}' must be {allowed}, got {value!r}")


def _check_fields(obj, source: str, ranges: Mapping[str, tuple[float, float, bool, bool]],
                  integers: Sequence[str] = ()) -> None:
    """Every field a finite number within ``ranges[name] = (lo, hi, lo_open, hi_open)``."""
    for f in fields(obj):
        if f.name not in ranges:
            continue
        v = getattr(obj, f.name)
        lo, hi, lo_open, hi_open = ranges[f.name]
        allowed = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        if f.name in integers:
            if isinstance(v, bool) or not isinstance(v, int):
                raise _field_error(source, f.name, v, f"an integer in {allowed}")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _field_error(source, f.name, v, f"a finite number in {allowed}")
        if v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
            raise _field_error(source, f.name, v, f"in {allowed}")


class _ModelParams:
    """``from_mapping`` of the models' frozen params (``ConfigError`` naming the key, value and range)."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str):
        return _from_mapping(cls, values, source)


@dataclass(frozen=True)
class SocialForceParams(_ModelParams):
    """Social-force model parameters; names and defaults as pysocialforce's ``default.toml``
    (section_key): desired_force relaxation_time 0.5 s and goal_threshold 0.2 m; social_force
    factor 5.1, lambda_importance 2.0, gamma 0.35, n 2, n_prime 3 (Moussaid 2009);
    obstacle_force factor 10, sigma 0.2 m, threshold 3 m; group_coherence_force factor 3,
    group_repulsive_force factor 1 and threshold 0.55 m, group_gaze_force factor 4 and
    fov_phi 90 deg (Moussaid 2010); scene max_speed_multiplier 1.3 (Helbing & Molnar's cap)."""

    relaxation_time: float = 0.5
    goal_threshold: float = 0.2
    desired_factor: float = 1.0
    social_factor: float = 5.1
    lambda_importance: float = 2.0
    gamma: float = 0.35
    n: float = 2.0
    n_prime: float = 3.0
    obstacle_factor: float = 10.0
    obstacle_sigma: float = 0.2
    obstacle_threshold: float = 3.0
    group_coherence_factor: float = 3.0
    group_repulsive_factor: float = 1.0
    group_repulsive_threshold: float = 0.55
    group_gaze_factor: float = 4.0
    group_gaze_fov_phi: float = 90.0
    max_speed_multiplier: float = 1.3
    time_step: float = 0.05
    perturbation: float = 0.01

    def __post_init__(self) -> None:
        _check_fields(self, "social_force", _SF_RANGES)


_SF_RANGES = {
    "relaxation_time": (0.0, 10.0, True, False), "goal_threshold": (0.0, 5.0, True, False),
    "desired_factor": (0.0, 100.0, False, False), "social_factor": (0.0, 100.0, False, False),
    "lambda_importance": (0.0, 100.0, False, False), "gamma": (0.0, 10.0, True, False),
    "n": (0.0, 100.0, False, False), "n_prime": (0.0, 100.0, False, False),
    "obstacle_factor": (0.0, 1000.0, False, False), "obstacle_sigma": (0.0, 10.0, True, False),
    "obstacle_threshold": (0.0, 100.0, False, False), "group_coherence_factor": (0.0, 100.0, False, False),
    "group_repulsive_factor": (0.0, 100.0, False, False), "group_repulsive_threshold": (0.0, 10.0, False, False),
    "group_gaze_factor": (0.0, 100.0, False, False), "group_gaze_fov_phi": (0.0, 180.0, False, False),
    "max_speed_multiplier": (1.0, 3.0, False, False), "time_step": (0.0, 0.5, True, False),
    "perturbation": (0.0, 0.1, False, False),
}


@dataclass(frozen=True)
class OrcaParams(_ModelParams):
    """ORCA parameters with RVO2's names (``neighborDist``, ``maxNeighbors``, ``timeHorizon``,
    ``timeHorizonObst``) and the values of its Blocks example (15 m, 10, 5 s, 5 s); RVO2 has
    no defaults of its own. The person's radius and preferred speed are the actor's
    ``radius`` and ``speed``; RVO2's ``maxSpeed`` is ``max_speed_multiplier`` x ``speed``.
    ``robot_cooperates``: false (default) the robot is taken not to avoid anyone, so people take
    the whole avoidance on themselves; true gives it the reciprocal half like another person.
    ``obstacle_rays``: the static geometry near a person is sampled along this many rays of
    the distance field, each hit a point obstacle avoided within ``time_horizon_obst``.
    ``robot_clearance``: added to the robot's disc (its reach) for the people: ORCA passes
    exactly tangent, and the robot, unlike an ORCA agent, turns and accelerates within a step."""

    neighbor_dist: float = 15.0
    max_neighbors: int = 10
    time_horizon: float = 5.0
    time_horizon_obst: float = 5.0
    robot_cooperates: bool = False
    obstacle_rays: int = 16
    robot_clearance: float = 0.1
    goal_threshold: float = 0.2
    max_speed_multiplier: float = 1.3
    time_step: float = 0.05
    perturbation: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.robot_cooperates, bool):
            raise _field_error("orca", "robot_cooperates", self.robot_cooperates, "true or false")
        _check_fields(self, "orca", _ORCA_RANGES, integers=("max_neighbors", "obstacle_rays"))


_ORCA_RANGES = {
    "neighbor_dist": (0.0, 100.0, True, False), "max_neighbors": (0, 1000, False, False),
    "time_horizon": (0.0, 100.0, True, False), "time_horizon_obst": (0.0, 100.0, True, False),
    "obstacle_rays": (4, 360, False, False), "robot_clearance": (0.0, 2.0, False, False),
    "goal_threshold": (0.0, 5.0, True, False), "max_speed_multiplier": (1.0, 3.0, False, False),
    "time_step": (0.0, 0.5, True, False), "perturbation": (0.0, 0.1, False, False),
}

MODEL_PARAMS = {"social_force": SocialForceParams, "orca": OrcaParams}
#: every key a person's entry (or the scenario's ``pedestrians:`` mapping) may set
PARAM_KEYS = frozenset(f.name for c in MODEL_PARAMS.values() for f in fields(c))


def _from_mapping(cls, values: Mapping[str, Any], source: str):
    """``cls`` from ``values``; a key no model knows is an error naming it, the other model's keys are left."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{source}: pedestrian parameters must be a mapping of name: value, got {values!r}")
    bad = sorted(set(values) - PARAM_KEYS)
    if bad:
        raise ConfigError(f"{source}: unknown pedestrian parameter {bad[0]!r} (known: {', '.join(sorted(PARAM_KEYS))})")
    names = {f.name for f in fields(cls)}
    try:
        return cls(**{k: v for k, v in values.items() if k in names})
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def model_params(behavior: str, defaults: Mapping[str, Any] | None, overrides: Mapping[str, Any], *, source: str):
    """The frozen params of ``behavior`` from the scenario's ``pedestrians:`` defaults and a person's own keys."""
    if behavior not in MODEL_PARAMS:
        return None
    merged = {**(defaults or {}), **overrides}
    return MODEL_PARAMS[behavior].from_mapping(merged, source=source)


def params_json(params) -> dict[str, Any]:
    """The fields of ``params`` that differ from the defaults (a scenario entry stays short)."""
    default = type(params)()
    return {k: v for k, v in asdict(params).items() if v != getattr(default, k)}


# --- the static geometry ------------------------------------------------------------------------

@dataclass(frozen=True)
class SolidField:
    """Solid cells (walls, unknown space, obstacles) and, per cell, the nearest solid cell
    (a Euclidean distance transform over cell centres); off the grid counts as solid."""

    solid: np.ndarray          # bool [rows, cols]
    near_r: np.ndarray         # int32: row of the nearest solid cell
    near_c: np.ndarray
    dist: np.ndarray           # float32: centre to the nearest solid cell's centre (cells)
    origin_x: float
    origin_y: float
    resolution: float

    @classmethod
    def build(cls, solid: np.ndarray, frame, obstacles=()) -> "SolidField":
        """From a solid mask on ``frame`` plus the obstacles' outlines (cells within half a
        cell diagonal of an outline are solid, so the grid covers each obstacle)."""
        from scipy.ndimage import distance_transform_edt

        solid = np.array(solid, dtype=bool, copy=True)
        res = frame.resolution
        for o in obstacles:
            _stamp_polygon(solid, o.polygon(), frame.origin_x, frame.origin_y, res, 0.5 * math.sqrt(2.0) * res)
        padded = np.pad(solid, 1, constant_values=True)
        if padded.all():
            raise ConfigError("the map has no free cell for people to walk in")
        dist, (ir, ic) = distance_transform_edt(~padded, return_indices=True)
        return cls(padded, (ir - 1).astype(np.int32), (ic - 1).astype(np.int32), dist.astype(np.float32),
                   frame.origin_x - res, frame.origin_y - res, res)

    @classmethod
    def from_world(cls, world) -> "SolidField":
        """The simulator world's solid geometry: its cost map's lethal and unknown cells, its obstacles."""
        from ..map.costmap import LETHAL

        return cls.build(world.costmap.cost >= LETHAL, world.costmap.frame, world.obstacles)

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the nearest solid cell's square (0 inside one)."""
        return float(_clearance(self.solid, self.near_r, self.near_c, self.origin_x, self.origin_y,
                                self.resolution, x, y)[0])


def _stamp_polygon(solid, poly, x0, y0, res, grow) -> None:
    """Mark cells whose centre lies within ``grow`` of the convex polygon ``poly``."""
    lo = np.floor((poly.min(axis=0) - grow - (x0, y0)) / res).astype(int)
    hi = np.ceil((poly.max(axis=0) + grow - (x0, y0)) / res).astype(int)
    c0, r0 = max(lo[0], 0), max(lo[1], 0)
    c1, r1 = min(hi[0], solid.shape[1]), min(hi[1], solid.shape[0])
    if c0 >= c1 or r0 >= r1:
        return
    cx = x0 + (np.arange(c0, c1) + 0.5) * res
    cy = y0 + (np.arange(r0, r1) + 0.5) * res
    px, py = np.meshgrid(cx, cy)
    inside = np.full(px.shape, -np.inf)
    edges = np.roll(poly, -1, axis=0) - poly
    sign = 1.0 if _area(poly) > 0 else -1.0     # outward normal (ey, -ex) of a counter-clockwise outline
    for (ax, ay), (ex, ey) in zip(poly, edges):
        inside = np.maximum(inside, sign * ((px - ax) * ey - (py - ay) * ex) / math.hypot(ex, ey))
    solid[r0:r1, c0:c1] |= inside <= grow


def _area(poly) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@njit(cache=True)
def _clearance(solid, near_r, near_c, x0, y0, res, x, y):
    """(distance, nx, ny): from (x, y) to the nearest solid cell square among the transform's
    answers for its cell and the 8 around it, and the unit normal pointing away from it."""
    h, w = solid.shape
    c = int(math.floor((x - x0) / res))
    r = int(math.floor((y - y0) / res))
    c = min(max(c, 0), w - 1)
    r = min(max(r, 0), h - 1)
    best = np.inf
    bx, by = x, y
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            rr, cc = r + dr, c + dc
            if rr < 0 or rr >= h or cc < 0 or cc >= w:
                continue
            sr = near_r[rr, cc] + 1
            sc = near_c[rr, cc] + 1
            qx = min(max(x, x0 + sc * res), x0 + (sc + 1) * res)
            qy = min(max(y, y0 + sr * res), y0 + (sr + 1) * res)
            d = math.hypot(x - qx, y - qy)
            if d < best:
                best, bx, by = d, qx, qy
    if best > 1e-12:
        return best, (x - bx) / best, (y - by) / best
    return 0.0, 0.0, 0.0


# --- social force ---------------------------------------------------------------------------------

# columns of the per-person social-force parameter table
SF_TAU, SF_DESIRED, SF_A, SF_LAMBDA, SF_GAMMA, SF_N, SF_NP, SF_OBST, SF_SIGMA, SF_THRESH, SF_COH, SF_REP, \
    SF_REP_D, SF_GAZE, SF_FOV = range(15)


def _sf_row(p: SocialForceParams) -> list[float]:
    return [p.relaxation_time, p.desired_factor, p.social_factor, p.lambda_importance, p.gamma, p.n, p.n_prime,
            p.obstacle_factor, p.obstacle_sigma, p.obstacle_threshold, p.group_coherence_factor,
            p.group_repulsive_factor, p.group_repulsive_threshold, p.group_gaze_factor,
            math.radians(p.group_gaze_fov_phi)]


#: pairs with exp(-d / B) below this are skipped: their force is under 5.1e-9 (A x it)
SF_NEGLIGIBLE = 1e-9


@njit(cache=True)
def interaction_force(xi, yi, vxi, vyi, xj, yj, vxj, vyj, A, lam, gamma, n, n_prime):
    """Moussaid et al. (2009): the force on person i from person j. e is the unit vector from
    i to j, D = lam (v_i - v_j) + e and t = D / |D|, B = gamma |D|, theta the angle from t to
    e in (-pi, pi]; f = -A exp(-d / B) [exp(-(n' B theta)^2) t + sign(theta) exp(-(n B theta)^2) n_t]
    with n_t t turned a quarter left: slowed down by who is ahead and turned away from them.
    Zero where exp(-d / B) < SF_NEGLIGIBLE."""
    dx, dy = xj - xi, yj - yi
    d = math.hypot(dx, dy)
    if d < 1e-9:
        return 0.0, 0.0
    ex, ey = dx / d, dy / d
    Dx = lam * (vxi - vxj) + ex
    Dy = lam * (vyi - vyj) + ey
    Dn = math.hypot(Dx, Dy)
    if Dn < 1e-9:
        return 0.0, 0.0
    B = gamma * Dn
    if d > -math.log(SF_NEGLIGIBLE) * B:
        return 0.0, 0.0
    tx, ty = Dx / Dn, Dy / Dn
    theta = math.atan2(tx * ey - ty * ex, tx * ex + ty * ey)
    fv = -A * math.exp(-d / B - (n_prime * B * theta) ** 2)
    fa = 0.0
    if theta != 0.0:
        fa = -A * math.copysign(1.0, theta) * math.exp(-d / B - (n * B * theta) ** 2)
    return fv * tx - fa * ty, fv * ty + fa * tx


@njit(cache=True)
def _pair_forces(pos, vel, P):
    """``[i, j]``: the force on person i from person j. D, B and theta of (j, i) are those of
    (i, j) with D negated, bit for bit (IEEE negation and subtraction are exact under a sign
    change), so between two people with the same interaction parameters f_ji = -f_ij exactly
    and each such pair is evaluated once."""
    n = pos.shape[0]
    out = np.zeros((n, n, 2))
    for i in range(n):
        for j in range(i + 1, n):
            gx, gy = interaction_force(pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], pos[j, 0], pos[j, 1], vel[j, 0],
                                       vel[j, 1], P[i, SF_A], P[i, SF_LAMBDA], P[i, SF_GAMMA], P[i, SF_N],
                                       P[i, SF_NP])
            out[i, j, 0], out[i, j, 1] = gx, gy
            if (P[j, SF_A] == P[i, SF_A] and P[j, SF_LAMBDA] == P[i, SF_LAMBDA] and P[j, SF_GAMMA] == P[i, SF_GAMMA]
                    and P[j, SF_N] == P[i, SF_N] and P[j, SF_NP] == P[i, SF_NP]):
                out[j, i, 0], out[j, i, 1] = -gx, -gy
            else:
                gx, gy = interaction_force(pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1], pos[i, 0], pos[i, 1],
                                           vel[i, 0], vel[i, 1], P[j, SF_A], P[j, SF_LAMBDA], P[j, SF_GAMMA],
                                           P[j, SF_N], P[j, SF_NP])
                out[j, i, 0], out[j, i, 1] = gx, gy
    return out


@njit(cache=True)
def _sf_forces(pos, vel, goal_dir, v0, moving, group, P, src_pos, src_vel, wall):
    """Total force on each person (N x 2): desired, person-person (the other people and the
    sources: robot, walking actors), nearest-solid and group terms. ``wall`` [i] = (gap, nx, ny):
    the gap between the disc and the nearest solid and the unit normal away from it."""
    n = pos.shape[0]
    m = src_pos.shape[0]
    out = np.zeros((n, 2))
    pair = _pair_forces(pos, vel, P)
    for i in range(n):
        tau = P[i, SF_TAU]
        if moving[i]:
            fx = (v0[i] * goal_dir[i, 0] - vel[i, 0]) / tau
            fy = (v0[i] * goal_dir[i, 1] - vel[i, 1]) / tau
        else:     # arrived: come to rest
            fx = -vel[i, 0] / tau
            fy = -vel[i, 1] / tau
        fx *= P[i, SF_DESIRED]
        fy *= P[i, SF_DESIRED]
        for j in range(n):      # summed in the same order as ever: the same bits
            if j != i:
                fx += pair[i, j, 0]
                fy += pair[i, j, 1]
        for j in range(m):
            gx, gy = interaction_force(pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], src_pos[j, 0], src_pos[j, 1],
                                       src_vel[j, 0], src_vel[j, 1], P[i, SF_A], P[i, SF_LAMBDA], P[i, SF_GAMMA],
                                       P[i, SF_N], P[i, SF_NP])
            fx += gx
            fy += gy
        gap = wall[i, 0]
        if gap < P[i, SF_THRESH]:
            k = P[i, SF_OBST] * math.exp(-max(gap, 0.0) / P[i, SF_SIGMA])
            fx += k * wall[i, 1]
            fy += k * wall[i, 2]
        if group[i] >= 0:
            # centre of the other members; coherence (pull to it past (size - 1) / 2), gaze, repulsion
            cx = cy = 0.0
            size = 0
            rx = ry = 0.0
            for j in range(n):
                if j != i and group[j] == group[i]:
                    cx += pos[j, 0]
                    cy += pos[j, 1]
                    size += 1
                    ddx, ddy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
                    if math.hypot(ddx, ddy) < P[i, SF_REP_D]:
                        rx += ddx
                        ry += ddy
            if size > 0:
                fx += P[i, SF_REP] * rx
                fy += P[i, SF_REP] * ry
                all_x = (cx + pos[i, 0]) / (size + 1)
                all_y = (cy + pos[i, 1]) / (size + 1)
                kx, ky = all_x - pos[i, 0], all_y - pos[i, 1]
                kd = math.hypot(kx, ky)
                if kd > 0.5 * size and kd > 1e-9:
                    fx += P[i, SF_COH] * kx / kd
                    fy += P[i, SF_COH] * ky / kd
                ox, oy = cx / size - pos[i, 0], cy / size - pos[i, 1]
                od = math.hypot(ox, oy)
                if od > 1e-9 and moving[i]:
                    cosang = (goal_dir[i, 0] * ox + goal_dir[i, 1] * oy) / od
                    ang = math.acos(min(1.0, max(-1.0, cosang)))
                    if ang > P[i, SF_FOV]:
                        rot = ang - P[i, SF_FOV]
                        fx -= P[i, SF_GAZE] * rot * goal_dir[i, 0]
                        fy -= P[i, SF_GAZE] * rot * goal_dir[i, 1]
        out[i, 0] = fx
        out[i, 1] = fy
    return out


# --- ORCA (RVO2's linear programs) ----------------------------------------------------------------

RVO_EPSILON = 1e-5


@njit(cache=True)
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True)
def _lp1(lines, line_no, radius, opt_x, opt_y, direction_opt, result):
    """RVO2's linearProgram1: the best point on line ``line_no`` within the speed circle and the earlier lines."""
    px, py, dx, dy = lines[line_no, 0], lines[line_no, 1], lines[line_no, 2], lines[line_no, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left, t_right = -dot - sq, -dot + sq
    for i in range(line_no):
        denom = _det(dx, dy, lines[i, 2], lines[i, 3])
        numer = _det(lines[i, 2], lines[i, 3], px - lines[i, 0], py - lines[i, 1])
        if abs(denom) <= RVO_EPSILON:
            if numer < 0.0:
                return False
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if opt_x * dx + opt_y * dy > 0.0 else t_left
    else:
        t = dx * (opt_x - px) + dy * (opt_y - py)
        t = min(max(t, t_left), t_right)
    result[0] = px + t * dx
    result[1] = py + t * dy
    return True


@njit(cache=True)
def _lp2(lines, count, radius, opt_x, opt_y, direction_opt, result):
    """RVO2's linearProgram2: the velocity nearest the optimum meeting every line; returns the
    index of the first line that cannot be met (``count`` when all are)."""
    if direction_opt:
        result[0], result[1] = opt_x * radius, opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        s = radius / math.hypot(opt_x, opt_y)
        result[0], result[1] = opt_x * s, opt_y * s
    else:
        result[0], result[1] = opt_x, opt_y
    for i in range(count):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1]) > 0.0:
            tx, ty = result[0], result[1]
            if not _lp1(lines, i, radius, opt_x, opt_y, direction_opt, result):
                result[0], result[1] = tx, ty
                return i
    return count


@njit(cache=True)
def _lp3(lines, count, n_obst, begin, radius, result, scratch):
    """RVO2's linearProgram3: when infeasible, the velocity that violates the agents' lines
    least (the first ``n_obst`` lines stay hard)."""
    distance = 0.0
    for i in range(begin, count):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1]) > distance:
            k = 0
            for j in range(n_obst):
                scratch[k, :] = lines[j, :]
                k += 1
            for j in range(n_obst, i):
                det = _det(lines[i, 2], lines[i, 3], lines[j, 2], lines[j, 3])
                if abs(det) <= RVO_EPSILON:
                    if lines[i, 2] * lines[j, 2] + lines[i, 3] * lines[j, 3] > 0.0:
                        continue
                    qx = 0.5 * (lines[i, 0] + lines[j, 0])
                    qy = 0.5 * (lines[i, 1] + lines[j, 1])
                else:
                    s = _det(lines[j, 2], lines[j, 3], lines[i, 0] - lines[j, 0], lines[i, 1] - lines[j, 1]) / det
                    qx = lines[i, 0] + s * lines[i, 2]
                    qy = lines[i, 1] + s * lines[i, 3]
                ddx, ddy = lines[j, 2] - lines[i, 2], lines[j, 3] - lines[i, 3]
                dn = math.hypot(ddx, ddy)
                scratch[k, 0], scratch[k, 1] = qx, qy
                scratch[k, 2], scratch[k, 3] = ddx / dn, ddy / dn
                k += 1
            tx, ty = result[0], result[1]
            if _lp2(scratch, k, radius, -lines[i, 3], lines[i, 2], True, result) < k:
                result[0], result[1] = tx, ty
            distance = _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1])


@njit(cache=True)
def _orca_line(rpx, rpy, rvx, rvy, combined, inv_horizon, inv_step, vx, vy, share, out, k):
    """RVO2's half-plane for one neighbour (relative position and velocity), the
    responsibility ``share`` of the change (0.5 reciprocal, 1 when the other does not avoid)."""
    dist_sq = rpx * rpx + rpy * rpy
    comb_sq = combined * combined
    if dist_sq > comb_sq:
        wx, wy = rvx - inv_horizon * rpx, rvy - inv_horizon * rpy
        w_sq = wx * wx + wy * wy
        dot1 = wx * rpx + wy * rpy
        if dot1 < 0.0 and dot1 * dot1 > comb_sq * w_sq:
            wl = math.sqrt(w_sq)
            ux_, uy_ = wx / wl, wy / wl
            dx, dy = uy_, -ux_
            ux, uy = (combined * inv_horizon - wl) * ux_, (combined * inv_horizon - wl) * uy_
        else:
            leg = math.sqrt(dist_sq - comb_sq)
            if _det(rpx, rpy, wx, wy) > 0.0:
                dx = (rpx * leg - rpy * combined) / dist_sq
                dy = (rpx * combined + rpy * leg) / dist_sq
            else:
                dx = -(rpx * leg + rpy * combined) / dist_sq
                dy = -(-rpx * combined + rpy * leg) / dist_sq
            dot2 = rvx * dx + rvy * dy
            ux, uy = dot2 * dx - rvx, dot2 * dy - rvy
    else:
        wx, wy = rvx - inv_step * rpx, rvy - inv_step * rpy
        wl = math.hypot(wx, wy)
        if wl < 1e-12:
            wx, wy, wl = 1.0, 0.0, 1.0
        ux_, uy_ = wx / wl, wy / wl
        dx, dy = uy_, -ux_
        ux, uy = (combined * inv_step - wl) * ux_, (combined * inv_step - wl) * uy_
    out[k, 0] = vx + share * ux
    out[k, 1] = vy + share * uy
    out[k, 2] = dx
    out[k, 3] = dy


@njit(cache=True)
def _orca_velocities(pos, vel, pref, radius, vmax, orca_mask, O, src_pos, src_vel, src_rad, robot_share,
                     robot_clearance, obst_pts, obst_count, step):
    """New velocities of the ORCA people (rows where ``orca_mask``): obstacle lines from their
    ``obst_pts`` first (hard), then up to ``max_neighbors`` nearest people and sources within
    ``neighbor_dist``; other people share reciprocally when they are ORCA people too, walking
    actors do not avoid (share 1), the robot (source 0) gets ``robot_share[i]`` and its disc
    ``robot_clearance[i]`` more radius.
    ``O`` [i] = (neighbor_dist, max_neighbors, time_horizon, time_horizon_obst)."""
    n = pos.shape[0]
    m = src_pos.shape[0]
    out = vel.copy()
    max_lines = obst_pts.shape[1] + n + m
    lines = np.empty((max_lines, 4))
    scratch = np.empty((max_lines, 4))
    nb_d = np.empty(n + m)
    nb_i = np.empty(n + m, np.int64)
    result = np.empty(2)
    for i in range(n):
        if not orca_mask[i]:
            continue
        vx, vy = vel[i, 0], vel[i, 1]
        k = 0
        inv_obst = 1.0 / O[i, 3]
        for q in range(obst_count[i]):
            _orca_line(obst_pts[i, q, 0] - pos[i, 0], obst_pts[i, q, 1] - pos[i, 1], vx, vy, radius[i], inv_obst,
                       1.0 / step, vx, vy, 1.0, lines, k)
            k += 1
        n_obst = k
        # nearest neighbours within range, closest first (RVO2's kd-tree query keeps the closest maxNeighbors)
        cnt = 0
        cap = int(O[i, 1])
        range_sq = O[i, 0] * O[i, 0]
        for j in range(n + m):
            if j == i:
                continue
            if j < n:
                ddx, ddy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            else:
                ddx, ddy = src_pos[j - n, 0] - pos[i, 0], src_pos[j - n, 1] - pos[i, 1]
            d2 = ddx * ddx + ddy * ddy
            if d2 >= range_sq:
                continue
            if cnt == cap and (cap == 0 or d2 >= nb_d[cnt - 1]):
                continue
            p = cnt if cnt < cap else cap - 1
            while p > 0 and nb_d[p - 1] > d2:
                nb_d[p] = nb_d[p - 1]
                nb_i[p] = nb_i[p - 1]
                p -= 1
            nb_d[p] = d2
            nb_i[p] = j
            if cnt < cap:
                cnt += 1
        inv_h = 1.0 / O[i, 2]
        for q in range(cnt):
            j = nb_i[q]
            if j < n:
                ox, oy, ovx, ovy, orad = pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1], radius[j]
                share = 0.5 if orca_mask[j] else 1.0
            else:
                ox, oy = src_pos[j - n, 0], src_pos[j - n, 1]
                ovx, ovy, orad = src_vel[j - n, 0], src_vel[j - n, 1], src_rad[j - n]
                share = 1.0
                if j == n:
                    share = robot_share[i]
                    orad += robot_clearance[i]
            _orca_line(ox - pos[i, 0], oy - pos[i, 1], vx - ovx, vy - ovy, radius[i] + orad, inv_h, 1.0 / step,
                       vx, vy, share, lines, k)
            k += 1
        fail = _lp2(lines, k, vmax[i], pref[i, 0], pref[i, 1], False, result)
        if fail < k:
            _lp3(lines, k, n_obst, fail, vmax[i], result, scratch)
        out[i, 0], out[i, 1] = result[0], result[1]
    return out


@njit(cache=True)
def _obstacle_points(pos, radius, vmax, horizon, rays, solid, dist, x0, y0, res, pts, count):
    """Points of the solid geometry near each ORCA person (``rays[i]`` > 0): along ``rays[i]``
    evenly spread rays, sphere-traced on the distance field out to RVO2's obstacle range
    ``horizon x vmax + radius``; each ray's first solid cell gives one point. A step is the
    cell's distance to solid less 1.5 cells (a bound for any point of the cell), at least half a cell."""
    n = pos.shape[0]
    h, w = solid.shape
    for i in range(n):
        count[i] = 0
        nr = rays[i]
        if nr <= 0:
            continue
        limit = (horizon[i] * vmax[i] + radius[i]) / res
        gx, gy = (pos[i, 0] - x0) / res, (pos[i, 1] - y0) / res
        for k in range(nr):
            a = 2.0 * math.pi * k / nr
            dx, dy = math.cos(a), math.sin(a)
            t = 0.0
            while t <= limit:
                px, py = gx + t * dx, gy + t * dy
                c, r = int(math.floor(px)), int(math.floor(py))
                if r < 0 or r >= h or c < 0 or c >= w or solid[r, c]:
                    pts[i, count[i], 0] = x0 + px * res
                    pts[i, count[i], 1] = y0 + py * res
                    count[i] += 1
                    break
                t += max(dist[r, c] - 1.5, 0.5)


@njit(cache=True)
def _guarded_step(pos, new_pos, vel, radius, solid, near_r, near_c, x0, y0, res):
    """Take each person's step unless it ends with the disc in a solid cell: then only its part
    along the wall (and the velocity's), or no step. People never enter solid geometry."""
    n = pos.shape[0]
    for i in range(n):
        x, y = new_pos[i, 0], new_pos[i, 1]
        d, nx, ny = _clearance(solid, near_r, near_c, x0, y0, res, x, y)
        if d >= radius[i]:
            continue
        sx, sy = x - pos[i, 0], y - pos[i, 1]
        inward = sx * nx + sy * ny
        if inward < 0.0:
            sx -= inward * nx
            sy -= inward * ny
        vin = vel[i, 0] * nx + vel[i, 1] * ny
        if vin < 0.0:
            vel[i, 0] -= vin * nx
            vel[i, 1] -= vin * ny
        x, y = pos[i, 0] + sx, pos[i, 1] + sy
        if _clearance(solid, near_r, near_c, x0, y0, res, x, y)[0] >= radius[i]:
            new_pos[i, 0], new_pos[i, 1] = x, y
        else:
            new_pos[i, 0], new_pos[i, 1] = pos[i, 0], pos[i, 1]
            vel[i, 0] = vel[i, 1] = 0.0


@njit(cache=True)
def _wall_terms(pos, radius, solid, near_r, near_c, x0, y0, res, out):
    """Per person (gap to the nearest solid, unit normal away from it)."""
    for i in range(pos.shape[0]):
        d, nx, ny = _clearance(solid, near_r, near_c, x0, y0, res, pos[i, 0], pos[i, 1])
        out[i, 0] = d - radius[i]
        out[i, 1] = nx
        out[i, 2] = ny


# --- one control period ----------------------------------------------------------------------

MODE_CODES = {"once": 0, "loop": 1, "pingpong": 2}


@njit(cache=True)
def _advance_targets(pos, pts, npts, mode, target, direction, done, goal_tol):
    """Next waypoint for whoever is within ``goal_tol`` of theirs (once / loop / pingpong)."""
    for k in range(pos.shape[0]):
        if done[k]:
            continue
        tg = target[k]
        if math.hypot(pts[k, tg, 0] - pos[k, 0], pts[k, tg, 1] - pos[k, 1]) > goal_tol[k]:
            continue
        nxt = tg + direction[k]
        if 0 <= nxt < npts[k]:
            target[k] = nxt
        elif mode[k] == 0:
            done[k] = True
        elif mode[k] == 1:
            target[k] = 0
        else:
            direction[k] = -direction[k]
            target[k] = tg + direction[k]


@njit(cache=True)
def _advance(pos, vel, t, h, substeps, v0, vmax, radius, start_time, uniforms, perturb, pts, npts, mode, target,
             direction, done, goal_tol, is_orca, group, P, O, rays, robot_share, robot_clearance, robot, src_pos, src_vel,
             src_rad, solid, near_r, near_c, dist, x0, y0, res, obst_pts, obst_cnt):
    """Move the people through ``substeps`` steps of ``h`` (in place): waypoints, preferred
    velocities (+ the seeded perturbation: ``uniforms`` [s, i] = (magnitude / perturb, angle / 2 pi)),
    then the social-force update (semi-implicit Euler, capped at ``vmax``) or ORCA's velocity,
    then the wall guard. ``robot`` = (x, y, vx, vy) at ``t``, extrapolated into ``src_pos`` /
    ``src_vel`` row 0; rows 1.. hold the walking actors at each sub-step."""
    n = pos.shape[0]
    for s in range(substeps):
        src_pos[s, 0, 0] = robot[0] + robot[2] * s * h
        src_pos[s, 0, 1] = robot[1] + robot[3] * s * h
        src_vel[s, 0, 0] = robot[2]
        src_vel[s, 0, 1] = robot[3]
    wall = np.zeros((n, 3))
    goal_dir = np.zeros((n, 2))
    pref = np.zeros((n, 2))
    moving = np.zeros(n, dtype=np.bool_)
    any_orca = False
    any_sf = False
    for i in range(n):
        if is_orca[i]:
            any_orca = True
        else:
            any_sf = True
    for s in range(substeps):
        ts = t + s * h
        _advance_targets(pos, pts, npts, mode, target, direction, done, goal_tol)
        for i in range(n):
            moving[i] = False
            goal_dir[i, 0] = goal_dir[i, 1] = 0.0
            pref[i, 0] = pref[i, 1] = 0.0
            if done[i] or ts < start_time[i] - 1e-9:
                continue
            dx, dy = pts[i, target[i], 0] - pos[i, 0], pts[i, target[i], 1] - pos[i, 1]
            to_go = math.hypot(dx, dy)
            if to_go <= 1e-9:
                continue
            mag = uniforms[s, i, 0] * perturb[i]
            ang = 2.0 * math.pi * uniforms[s, i, 1]
            px = v0[i] * dx / to_go + mag * math.cos(ang)
            py = v0[i] * dy / to_go + mag * math.sin(ang)
            sp = math.hypot(px, py)
            moving[i] = True
            pref[i, 0], pref[i, 1] = px, py
            goal_dir[i, 0], goal_dir[i, 1] = px / sp, py / sp
        new_vel = vel.copy()
        if any_sf:
            _wall_terms(pos, radius, solid, near_r, near_c, x0, y0, res, wall)
            speeds = np.sqrt(pref[:, 0] ** 2 + pref[:, 1] ** 2)
            force = _sf_forces(pos, vel, goal_dir, speeds, moving, group, P, src_pos[s], src_vel[s], wall)
            for i in range(n):
                if is_orca[i]:
                    continue
                vx = vel[i, 0] + h * force[i, 0]
                vy = vel[i, 1] + h * force[i, 1]
                sp = math.hypot(vx, vy)
                if sp > vmax[i]:
                    vx *= vmax[i] / sp
                    vy *= vmax[i] / sp
                new_vel[i, 0], new_vel[i, 1] = vx, vy
        if any_orca:
            _obstacle_points(pos, radius, vmax, O[:, 3].copy(), rays, solid, dist, x0, y0, res, obst_pts, obst_cnt)
            v = _orca_velocities(pos, vel, pref, radius, vmax, is_orca, O, src_pos[s], src_vel[s], src_rad,
                                 robot_share, robot_clearance, obst_pts, obst_cnt, h)
            for i in range(n):
                if is_orca[i]:
                    new_vel[i, 0], new_vel[i, 1] = v[i, 0], v[i, 1]
        new_pos = np.empty_like(pos)
        for i in range(n):
            if ts < start_time[i] - 1e-9:
                new_vel[i, 0] = new_vel[i, 1] = 0.0
            new_pos[i, 0] = pos[i, 0] + h * new_vel[i, 0]
            new_pos[i, 1] = pos[i, 1] + h * new_vel[i, 1]
        _guarded_step(pos, new_pos, new_vel, radius, solid, near_r, near_c, x0, y0, res)
        pos[:, :] = new_pos
        vel[:, :] = new_vel


# --- the driver ----------------------------------------------------------------------------------

class PeopleDriver:
    """Moves the actors of one run when some of them react: the ``waypoints`` ones through an
    :class:`ActorDriver` (as always), the others by their model, who see those, each other and
    the robot (a disc of ``robot_reach`` at its pose and velocity). Same interface as
    ActorDriver: ``period(t, robot_xy, robot_velocity)`` at each control period, then
    ``positions(t)`` for times inside it and ``velocities()`` for the period's velocities."""

    def __init__(self, actors, robot_reach: float, *, period: float, geometry: SolidField, seed: int = 0):
        from .obstacles import ActorDriver

        self.actors = tuple(actors)
        self.reach = float(robot_reach)
        self.period_s = float(period)
        self.geometry = geometry
        self.people = [i for i, a in enumerate(self.actors) if a.behavior != "waypoints"]
        self.walkers = [i for i, a in enumerate(self.actors) if a.behavior == "waypoints"]
        self._walk = ActorDriver([self.actors[i] for i in self.walkers], robot_reach)
        people = [self.actors[i] for i in self.people]
        n = len(people)
        self.substeps = max(1, math.ceil(self.period_s / min(a.model.time_step for a in people) - 1e-9))
        self.step = self.period_s / self.substeps
        self.rng = np.random.default_rng(seed)
        self.radius = np.array([a.radius for a in people])
        self.v0 = np.array([a.speed for a in people])
        self.vmax = np.array([a.max_speed for a in people])
        self.start_time = np.array([a.start_time for a in people])
        self.perturb = np.array([a.model.perturbation for a in people])
        self.goal_tol = np.array([a.model.goal_threshold for a in people])
        self.is_orca = np.array([a.behavior == "orca" for a in people], dtype=np.bool_)
        sf_groups = [a.group if a.behavior == "social_force" else None for a in people]
        keys = sorted({g for g in sf_groups if g is not None})
        self.group = np.array([keys.index(g) if g is not None else -1 for g in sf_groups], dtype=np.int64)
        sf, orca = SocialForceParams(), OrcaParams()
        self.P = np.array([_sf_row(a.model if a.behavior == "social_force" else sf) for a in people]).reshape(n, 15)
        self.O = np.array([[o.neighbor_dist, o.max_neighbors, o.time_horizon, o.time_horizon_obst]
                           for o in (a.model if a.behavior == "orca" else orca for a in people)]).reshape(n, 4)
        self.rays = np.array([a.model.obstacle_rays if a.behavior == "orca" else 0 for a in people], dtype=np.int64)
        self.robot_share = np.array([0.5 if a.behavior == "orca" and a.model.robot_cooperates else 1.0
                                     for a in people])
        self.robot_clearance = np.array([a.model.robot_clearance if a.behavior == "orca" else 0.0 for a in people])
        self._obst_pts = np.zeros((n, max(int(self.rays.max(initial=0)), 1), 2))
        self._obst_cnt = np.zeros(n, np.int64)
        width = max(len(a.waypoints) for a in people)
        self._pts = np.zeros((n, width, 2))
        for k, a in enumerate(people):
            self._pts[k, :len(a.waypoints)] = a.waypoints
        self._npts = np.array([len(a.waypoints) for a in people], dtype=np.int64)
        self._mode = np.array([MODE_CODES[a.mode] for a in people], dtype=np.int64)
        self._target = np.minimum(1, self._npts - 1).astype(np.int64)
        self._dir = np.ones(n, np.int64)
        self._done = self._npts == 1
        self.pos = self._pts[:, 0].copy()
        for k, i in enumerate(self.people):
            if geometry.clearance(*self.pos[k]) < self.radius[k]:
                raise ConfigError(f"actors[{i}]: 'waypoints'[0] {list(self.actors[i].waypoints[0])} puts the person "
                                  f"(radius {self.radius[k]:g} m) inside a wall or obstacle; move it into free space")
        self.vel = np.zeros((n, 2))
        self._p0, self._p1, self._v1 = self.pos.copy(), self.pos.copy(), self.vel.copy()
        self._end = None          # positions() at the period's end, as the loop asks for them most
        self._draw, self._draws = self.DRAWS, None
        self.t0 = -math.inf
        m = 1 + len(self.walkers)
        self._src_pos = np.zeros((self.substeps, m, 2))
        self._src_vel = np.zeros((self.substeps, m, 2))
        self._src_rad = np.array([self.reach] + [self.actors[i].radius for i in self.walkers])

    #: control periods of perturbation draws taken from the generator at once
    DRAWS = 256

    def _uniforms(self) -> np.ndarray:
        """The next period's (substeps, people, 2) uniform draws, taken in chunks (one sequence per seed)."""
        if self._draw >= self.DRAWS:
            self._draws = self.rng.uniform(0.0, 1.0, (self.DRAWS, self.substeps, len(self.people), 2))
            self._draw = 0
        self._draw += 1
        return self._draws[self._draw - 1]

    def period(self, t: float, robot_xy, robot_velocity=(0.0, 0.0)) -> None:
        """Commit the walk up to ``t`` and move everyone through the next control period."""
        self._walk.period(t, robot_xy)
        if t >= self.t0 + self.period_s - 1e-9:
            self._p0, self._p1 = self._p1, self._p0
            self._p1[:] = self._p0
            self.vel = self._v1
        elif t > self.t0:   # called early: where the period's straight line has them now
            self._p0 = self._p0 + (t - self.t0) / self.period_s * (self._p1 - self._p0)
            self._p1 = self._p0.copy()
            self.vel = self._v1
        else:               # again at the same time: from the same start
            self._p1 = self._p0.copy()
        self.t0 = t
        self.pos = self._p0
        h = self.step
        if self.walkers:
            v = self._walk.velocities()
            for s in range(self.substeps):
                self._src_pos[s, 1:] = self._walk.positions(t + s * h)
                self._src_vel[s, 1:] = v
        g = self.geometry
        self._v1 = vel = self.vel.copy()
        robot = np.array((robot_xy[0], robot_xy[1], robot_velocity[0], robot_velocity[1]), dtype=np.float64)
        _advance(self._p1, vel, t, h, self.substeps, self.v0, self.vmax, self.radius, self.start_time,
                 self._uniforms(), self.perturb, self._pts, self._npts, self._mode, self._target, self._dir,
                 self._done, self.goal_tol, self.is_orca, self.group, self.P, self.O, self.rays, self.robot_share,
                 self.robot_clearance, robot, self._src_pos, self._src_vel, self._src_rad, g.solid, g.near_r, g.near_c, g.dist, g.origin_x,
                 g.origin_y, g.resolution, self._obst_pts, self._obst_cnt)
        self._end = None

    def _mix(self, people, walkers):
        if not walkers:
            return people
        out = [None] * len(self.actors)
        for k, i in enumerate(self.people):
            out[i] = people[k]
        for k, i in enumerate(self.walkers):
            out[i] = walkers[k]
        return out

    def positions(self, t: float) -> list[tuple[float, float]]:
        f = (t - self.t0) / self.period_s
        if f >= 1.0 - 1e-9 and not self.walkers:
            if self._end is None:
                self._end = self._mix(list(map(tuple, self._p1.tolist())), [])
            return self._end
        f = min(max(f, 0.0), 1.0)
        p = self._p0 + f * (self._p1 - self._p0)
        return self._mix(list(map(tuple, p.tolist())), self._walk.positions(t) if self.walkers else [])

    def positions_array(self, t: float) -> np.ndarray:
        """``positions(t)`` as an (actors, 2) array (the same values), for placing the mocap bodies."""
        f = (t - self.t0) / self.period_s
        if f >= 1.0 - 1e-9 and not self.walkers:
            return self._p1.copy()
        f = min(max(f, 0.0), 1.0)
        p = self._p0 + f * (self._p1 - self._p0)
        if not self.walkers:
            return p
        out = np.empty((len(self.actors), 2))
        out[self.people] = p
        out[self.walkers] = self._walk.positions(t)
        return out

    def velocities(self) -> list[tuple[float, float]]:
        """Each actor's velocity (m/s, map frame) over the current period."""
        v = (self._p1 - self._p0) / self.period_s
        return self._mix(list(map(tuple, v.tolist())), self._walk.velocities() if self.walkers else [])


def make_driver(actors, robot_reach: float, *, period: float, world=None, geometry: SolidField | None = None,
                seed: int = 0):
    """The driver for one run: :class:`ActorDriver` when every actor walks its waypoints
    (today's behaviour, bit for bit), else a :class:`PeopleDriver` on ``geometry`` (default
    ``world.solid_field()``, the SimWorld's cached geometry)."""
    from .obstacles import ActorDriver

    if all(a.behavior == "waypoints" for a in actors):
        return ActorDriver(actors, robot_reach)
    if geometry is None:
        geometry = world.solid_field()
    return PeopleDriver(actors, robot_reach, period=period, geometry=geometry, seed=seed)
