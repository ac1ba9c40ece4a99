"""``gpp_sim/Nav-v0``: one closed-loop episode as a Gymnasium environment.

The agent drives the TurtleBot3 Burger of a scenario (``gpp-sim run``'s worlds, cost maps and
checkers) one control period (``1 / controller_frequency``, 50 ms by default) per ``step``.

Observation (a ``Dict``; ``observations`` picks the keys, default scan, goal, velocity):

- ``scan``: the newest lidar ranges (m, float32, one per ray); a ray with no return reads
  ``range_max``. The lidar runs at its own rate (5 Hz), so a scan repeats between updates.
- ``goal``: the goal in the robot frame: x, y (m) and the yaw error (rad, in [-pi, pi)).
- ``velocity``: measured (v, w) from the wheel encoders (m/s, rad/s), within twice the limits.
- ``costmap`` (option): the local cost map (costmap_2d values, uint8, rows from the bottom;
  needs perception).
- ``plan`` (option): the next ``plan_poses`` poses of the navigator's current plan, in the
  robot frame (x, y, yaw), every ``plan_stride`` poses from the one nearest the robot;
  the last pose repeats past the end.

Action: a ``Box`` (v, w) within the Burger's limits; values outside are clipped to them (as
MuJoCo's ``ctrlrange`` would clamp), a NaN raises ``ValueError``.

Reward, each step: ``progress`` (1 per metre) x the decrease of the distance left along the
episode's first plan (from the plan point nearest the robot), - ``time_penalty`` (0.01), and
at the end + ``arrival_reward`` (10) on arrival or - ``collision_penalty`` (10) on a
collision. Termination: arrival (the goal checker within its tolerances) and collision.
Truncation: the time limit (``max_time``, as ``gpp-sim run`` sets it) and no progress (the
progress checker: ``stuck``). ``info`` holds ``status`` (null while running), ``sim_time_s``,
``remaining_m`` and, at the end, ``result`` (run.json's keys).

``expert_action()`` gives the planner + controller stack's command for the current period
(Nav2's tree: replans, recoveries), for imitation and baselines. Seeding: ``reset(seed=...)``
seeds the sensor noise, so the same seed and actions give the same episode.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Sequence

import numpy as np

import gymnasium as gym
from gymnasium import spaces

from ..nav.checkers import angle_diff
from ..nav.path_handler import closest_point
from ..errors import ConfigError

OBSERVATIONS = ("scan", "goal", "velocity", "costmap", "plan")
DEFAULT_OBSERVATIONS = ("scan", "goal", "velocity")


def _scenario(scenario: Any, scenarios: Any):
    """A Scenario object, or the entry with id ``scenario`` of the file ``scenarios`` (default:
    the project's maps/scenarios.yaml); None: its first entry."""
    from ..resources import maps_dir
    from ..experiments.scenarios import Scenario, load_scenarios

    if isinstance(scenario, Scenario):
        return scenario
    path = scenarios if scenarios is not None else maps_dir() / "scenarios.yaml"
    items = load_scenarios(path)
    if not items:
        raise ValueError(f"{path}: holds no scenario")
    if scenario is None:
        return items[0]
    for s in items:
        if s.id == scenario:
            return s
    ids = ", ".join(s.id for s in items[:10])
    raise ValueError(f"scenario {scenario!r} is not in {path} (ids: {ids}{', ...' if len(items) > 10 else ''})")


def _frame_renderer(model, goal, tolerance: float):
    """The video's frame maker (``gpp-sim run``'s views and overlay) without a file: it renders,
    it never writes."""
    import tempfile
    from pathlib import Path

    from ..observers.video import VideoParams, VideoRecorder

    rec = VideoRecorder(model, Path(tempfile.gettempdir()) / "gpp_sim_render.mp4",
                        params=VideoParams(camera="both", overlay=True, width=480, height=360))
    rec.set_goal(goal, tolerance)
    return rec


class NavEnv(gym.Env):
    """One scenario's closed loop, stepped by an agent (module docstring: spaces, reward, ends)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, scenario: Any = None, *, scenarios: Any = None, params: Any = None,
                 observations: Sequence[str] = DEFAULT_OBSERVATIONS, plan_poses: int = 10, plan_stride: int = 5,
                 render_mode: str | None = None, progress: float = 1.0, time_penalty: float = 0.01,
                 arrival_reward: float = 10.0, collision_penalty: float = 10.0, world: Any = None):
        from ..episode import setup
        from ..nav.nav2_params import load_config

        self.scenario = _scenario(scenario, scenarios)
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ValueError(f"unknown observation option {unknown[0] if unknown else observations!r} "
                             f"(known: {', '.join(OBSERVATIONS)})")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not supported (use 'rgb_array' or None)")
        for name, v in (("plan_poses", plan_poses), ("plan_stride", plan_stride)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        self.observation_keys = tuple(observations)
        self.render_mode = render_mode
        self.plan_poses, self.plan_stride = plan_poses, plan_stride
        self.weights = dict(progress=progress, time_penalty=time_penalty, arrival_reward=arrival_reward,
                            collision_penalty=collision_penalty)
        s = self.scenario
        try:
            if isinstance(params, (str, bytes)) or hasattr(params, "__fspath__"):
                config = load_config(params, defaults={"planner": s.planner, **s.params})
            else:
                config = load_config(None, defaults={"planner": s.planner, **s.params, **dict(params or {})})
            self.setup = setup(s, config, world=world)
        except ConfigError as exc:
            raise ValueError(str(exc)) from None
        p = config.sim
        if "scan" in self.observation_keys and not p.lidar:
            raise ValueError("the scan observation needs the lidar: params lidar: true")
        if "costmap" in self.observation_keys and not p.navigator.perception:
            raise ValueError("the costmap observation needs perception (params perception: true)")
        w = self.setup.world
        drive = w.drive
        self.v_max, self.w_max = float(drive.max_linear_speed), float(drive.max_angular_speed)
        self.action_space = spaces.Box(low=np.array([-self.v_max, -self.w_max], np.float32),
                                       high=np.array([self.v_max, self.w_max], np.float32), dtype=np.float32)
        from ..world.lidar import LidarParams

        lp = LidarParams(rate_hz=p.lidar_frequency)
        self.range_max = float(lp.range_max)
        self._n_rays = int(lp.samples)
        f = w.occ.frame
        span = float(math.hypot(*f.size_m)) + 1.0
        self._span = span
        self._scan_src, self._scan_obs = None, None
        obs: dict[str, spaces.Space] = {}
        for k in self.observation_keys:
            if k == "scan":
                obs[k] = spaces.Box(0.0, self.range_max, (self._n_rays,), np.float32)
            elif k == "goal":
                obs[k] = spaces.Box(np.array([-span, -span, -math.pi], np.float32),
                                    np.array([span, span, math.pi], np.float32), dtype=np.float32)
            elif k == "velocity":
                hi = np.array([2 * self.v_max, 2 * self.w_max], np.float32)
                obs[k] = spaces.Box(-hi, hi, dtype=np.float32)
            elif k == "costmap":
                lc = config.sim.local_costmap
                n = (max(int(round(lc.height / lc.resolution)), 1), max(int(round(lc.width / lc.resolution)), 1))
                obs[k] = spaces.Box(0, 255, n, np.uint8)
            elif k == "plan":
                lo = np.tile(np.array([-span, -span, -math.pi], np.float32), (plan_poses, 1))
                obs[k] = spaces.Box(lo, -lo, dtype=np.float32)
        self.observation_space = spaces.Dict(obs)
        self.episode = None
        self._renderer = None

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        from ..errors import NoPathError

        options = dict(options or {})
        unknown = set(options) - {"start", "goal"}
        if unknown:
            raise ValueError(f"unknown reset option {sorted(unknown)[0]!r} (known: start, goal)")
        st = self.setup
        start = tuple(float(v) for v in options.get("start", self.scenario.start))
        goal = tuple(float(v) for v in options.get("goal", st.goal))
        noise_seed = int(self.np_random.integers(0, 2**31 - 1))
        params = replace(st.config.sim, seed=noise_seed)
        last = self.episode              # the ended episode's MjData and planner (same setup: same parameters)
        self.episode = ep = st.episode(params=params, scans="scan" in self.observation_keys or None,
                                       data=last.data if last is not None else None,
                                       planner=getattr(last, "planner", None))
        try:
            res = ep.reset(start, goal)
        except Exception as exc:  # InvalidPoseError and kin: the pose, not the physics
            raise ValueError(str(exc)) from None
        if res.status == "no_plan":
            raise NoPathError(f"scenario {self.scenario.id!r}: no plan from {start} to {goal}: {res.message}")
        self._route = np.asarray(res.plan_poses[:, :2], dtype=np.float64)
        seg = np.diff(self._route, axis=0)
        self._route_s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        self._route_k = 0
        self._scan_src = None
        self._remaining = self._remaining_now()
        self._trail = [start[:2]]
        return self._observation(), self._info()

    def step(self, action):
        done = self._begin_step(action)
        if not done:
            self.episode.physics()
            done = self.episode.end_step()
        return self._end_step(done)

    def _begin_step(self, action) -> bool:
        """The action checked, clipped and given to the episode (its period up to the physics);
        True when the episode ended before stepping."""
        ep = self.episode
        if ep is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must be (v, w), got shape {np.shape(action)}")
        if not np.isfinite(a).all():
            raise ValueError(f"action {a.tolist()} is not finite (NaN or inf): give (v, w) in m/s and rad/s")
        if ep.done:
            raise RuntimeError("the episode has ended: call reset()")
        return self._drive(float(a[0]), float(a[1]))

    def _drive(self, v: float, w: float) -> bool:
        """A finite (v, w), clipped to the robot's limits, to the running episode (:meth:`_begin_step`)."""
        v = min(max(v, -self.v_max), self.v_max)
        w = min(max(w, -self.w_max), self.w_max)
        return self.episode.begin_step((v, w))

    def _end_step(self, done: bool, out: dict[str, np.ndarray] | None = None, row: int = 0, info: bool = True):
        """Reward, ends, observation (into ``out``'s row ``row`` if given) and info (None unless
        ``info``: the vector environment reads :meth:`_info_values`) of the period just stepped."""
        ep = self.episode
        before = self._remaining
        self._remaining = self._remaining_now()
        wt = self.weights
        reward = wt["progress"] * (before - self._remaining) - wt["time_penalty"]
        terminated = truncated = False
        if done:
            status = ep.result().status
            terminated = status in ("arrived", "collision")
            truncated = not terminated
            reward += wt["arrival_reward"] if status == "arrived" else -wt["collision_penalty"] \
                if status == "collision" else 0.0
        if self.render_mode is not None:      # the trail is drawn by render() only
            x, y = ep.now[1][:2]
            if math.hypot(x - self._trail[-1][0], y - self._trail[-1][1]) > 0.02:
                self._trail.append((x, y))
        return self._observation(out, row), float(reward), terminated, truncated, self._info() if info else None

    def expert_action(self) -> np.ndarray:
        """The navigator's (v, w) for this period, clipped to the action space; pass it to
        :meth:`step` next (the navigator's state advances with each call)."""
        if self.episode is None or self.episode.done:
            raise RuntimeError("expert_action needs a running episode: call reset()")
        v, w = self.episode.expert_command()
        return np.array([min(max(v, -self.v_max), self.v_max), min(max(w, -self.w_max), self.w_max)],
                        dtype=np.float32)

    def render(self):
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        if self._renderer is None:
            self._renderer = _frame_renderer(self.setup.world.scene_model, self.episode.goal,
                                             self.setup.config.goal_checker.xy_goal_tolerance)
        ep = self.episode
        return self._renderer.render(self.setup.world.render_data(ep.data), plan_xy=ep.navigator.poses[:, :2],
                                     trail_xy=np.asarray(self._trail)).copy()

    def close(self):
        self._renderer = None
        self.episode = None

    # -- parts -------------------------------------------------------------------------------
    def _remaining_now(self) -> float:
        """Distance left along the first plan from the plan point nearest the robot among the 60
        from the last one on (so the route is not cut where it passes close to itself)."""
        x, y = self.episode.now[1][:2]
        k0 = self._route_k
        hi = min(len(self._route), k0 + 60)     # 60 poses (3 m at 0.05 m) ahead: more than a period's travel
        self._route_k = k = closest_point(self._route, k0, hi, x, y)
        return float(self._route_s[-1] - self._route_s[k])

    def _observation(self, out: dict[str, np.ndarray] | None = None, row: int = 0) -> dict[str, np.ndarray]:
        """The observation, in new arrays, or written into row ``row`` of the batched arrays ``out``
        (the vector environment's, so that nothing is allocated and stacked per step)."""
        ep = self.episode
        t, true_pose, pose, meas, _, _, _ = ep.now
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        spaces_ = self.observation_space.spaces
        if out is None:
            obs = {k: np.empty(spaces_[k].shape, spaces_[k].dtype) for k in self.observation_keys}
        else:
            obs = {k: out[k][row] for k in self.observation_keys}
        for k, dst in obs.items():
            if k == "scan":
                scan = ep.last_scan
                if scan is not self._scan_src:     # a new scan (5 Hz): convert once, reuse between scans
                    self._scan_src = scan
                    r = np.full(self._n_rays, self.range_max, np.float32)
                    if scan is not None:
                        ok = np.isfinite(scan.ranges)
                        r[ok] = np.minimum(scan.ranges[ok], self.range_max)
                    self._scan_obs = r
                dst[:] = self._scan_obs
            elif k == "goal":
                gx, gy, gyaw = ep.goal
                dx, dy = gx - x, gy - y
                lim = self._span
                dst[0] = min(max(c * dx + s * dy, -lim), lim)
                dst[1] = min(max(-s * dx + c * dy, -lim), lim)
                dst[2] = angle_diff(gyaw, yaw)
            elif k == "velocity":
                vl, wl = 2.0 * self.v_max, 2.0 * self.w_max
                dst[0] = min(max(meas[0], -vl), vl)
                dst[1] = min(max(meas[1], -wl), wl)
            elif k == "costmap":
                cost = ep.costmaps.local.cost
                h, w = min(dst.shape[0], cost.shape[0]), min(dst.shape[1], cost.shape[1])
                dst[:] = 0
                dst[:h, :w] = cost[:h, :w]
            elif k == "plan":
                poses = ep.navigator.poses
                near = closest_point(poses, 0, len(poses), x, y)
                idx = np.minimum(near + self.plan_stride * np.arange(self.plan_poses), len(poses) - 1)
                p = poses[idx]
                dx, dy = p[:, 0] - x, p[:, 1] - y
                yaw_err = (p[:, 2] - yaw + math.pi) % (2 * math.pi) - math.pi
                rel = np.column_stack([c * dx + s * dy, -s * dx + c * dy, yaw_err]).astype(np.float32)
                np.clip(rel, spaces_[k].low, spaces_[k].high, out=dst)
        return obs

    def _info(self) -> dict[str, Any]:
        status, sim_time, remaining, result = self._info_values()
        info = {"status": status, "sim_time_s": sim_time, "remaining_m": remaining}
        if result is not None:
            info["result"] = result
        return info

    def _info_values(self) -> tuple[str | None, float, float, dict | None]:
        """``info``'s status, sim_time_s, remaining_m and result (None while running)."""
        ep = self.episode
        if ep.done:
            r = ep.result()
            return r.status, float(ep.data.time), self._remaining, r.to_json()
        return None, float(ep.data.time), self._remaining, None
