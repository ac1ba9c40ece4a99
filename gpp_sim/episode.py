"""One closed-loop episode: the world, the Nav2 parts and the clock, stepped one control period at a time.

``Episode(world, params=...)`` owns everything a run changes; ``reset(start, goal)`` places the
robot, runs the cost maps once and plans; ``step()`` advances one control period and says
whether the episode has ended; ``result()`` is the :class:`gpp_sim.sim.RunResult`. Observers
(rerun, video, progress: :mod:`gpp_sim.observers.adapters`) get one :class:`Snapshot` per period and the
events through one interface; they only read. ``gpp-sim run``, ``batch`` and the real-map
suite run episodes through :func:`gpp_sim.sim.run`.

One period: read the pose (ground truth or odometry) and the wheel speeds; measure clearance
and the distance to actors down to the floor the stepping needs; take a scan when due and
fold it into the cost maps that are due; the goal checker, then the navigator (Nav2's tree)
gives the command, or the episode ends; the command goes to the wheels; observers see the
state; the physics steps one control period (in one call when nothing can be touched within
it, else step by step with contacts checked after each).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from .nav.checkers import CollisionChecker, GoalChecker, ProgressChecker, angle_diff
from .nav.control import make_controller
from .nav.collision_monitor import CollisionMonitor, monitor_footprint
from .errors import ConfigError, NoPathError
from .world.lidar import Lidar, LidarParams
from .nav.navigator import Navigator
from .metrics import MetricsParams, MetricsRecorder
from .world.obstacles import ACTOR_PREFIX
from .world.pedestrians import make_driver
from .world.sim_world import ClearanceMemo
from .nav.velocity_smoother import VelocitySmoother


def _seen_from(points_world: np.ndarray, true_pose, pose) -> np.ndarray:
    """Scan points placed round the pose the robot believes (odometry): each point keeps its
    offset from the robot as the sensor saw it."""
    if pose is true_pose or tuple(pose) == tuple(true_pose):
        return points_world
    x, y, th = true_pose
    c, s = math.cos(th), math.sin(th)
    d = points_world - (x, y)
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    ex, ey, eth = pose
    c, s = math.cos(eth), math.sin(eth)
    return np.column_stack([ex + c * local[:, 0] - s * local[:, 1], ey + s * local[:, 0] + c * local[:, 1]])


@dataclass(frozen=True, eq=False)
class Snapshot:
    """What observers see of one control period (read only; ``data`` is the live MjData)."""

    t: float
    true_pose: tuple[float, float, float]
    pose: tuple[float, float, float]          # what the navigator used (odometry or ground truth)
    cmd: tuple[float, float]
    meas: tuple[float, float]                  # measured (v, w) from the wheel encoders
    clearance: float
    cross_track_error: float
    carrot: Any
    candidates: Any                            # the controller's (rollouts (k, n, 2), chosen (n, 2)), or None
    plan_poses: np.ndarray
    replan_index: int
    plan_changed: bool                         # a new plan since the previous snapshot
    scan: Any                                  # the LidarScan taken this period, or None
    actors_xy: Sequence[tuple[float, float]]
    actor_radii: Sequence[float]
    costmaps: Any                              # the perception cost maps (global_cm, local), or None
    remaining_m: float
    data: Any


class Observer(Protocol):
    """Reads an episode as it runs: ``start`` after the first plan, ``period`` once per control
    period, ``event`` for each logged event, ``finish`` with the final state (``data`` is the
    episode's MjData) and the result. A failing output raises ``InputError``: the episode
    drops that observer and reports the error after the run."""

    wants_scans: bool   # whether it reads ``Snapshot.scan`` (scans are taken only when something does)

    def start(self, episode: "Episode") -> None: ...

    def period(self, snap: Snapshot) -> None: ...

    def event(self, t: float, text: str, level: str) -> None: ...

    def finish(self, episode: "Episode", result) -> None: ...


class Episode:
    """A closed-loop run in ``world`` (a :class:`gpp_sim.sim.SimWorld`, one episode at a time).

    ``planner_params`` / ``controller_params``: the typed objects (PlannerParams, the
    controller's params dataclass) as the CLI builds them, or flat mappings whose known keys
    are taken. ``scans``: take lidar scans (None: when something reads them: perception or an
    observer). ``data``: an MjData of ``world.model`` to reuse (reset to the model's defaults,
    as a new one starts), so that back-to-back episodes skip allocating one; ``planner``: the
    planner of an earlier episode with the same parameters, to reuse likewise (a plan depends
    on its cost map only; the planner keeps its buffers and kernels warm).
    """

    def __init__(self, world, *, params=None, planner_params: Mapping[str, Any] | Any = None,
                 controller_params: Mapping[str, Any] | Any = None, observers: Sequence[Observer] = (),
                 scans: bool | None = None, metrics_params=None, data=None, planner=None):
        from .sim import SimParams, contact_guard, CLEARANCE_REACH_M

        self.world = world
        self.params = p = params if params is not None else SimParams()
        self.observers = list(observers)
        # nothing computed that nothing reads: without perception only observers (or an agent) use scans
        self.scans = (p.navigator.perception or p.collision_monitor is not None
                      or any(getattr(o, "wants_scans", True) for o in self.observers) if scans is None else bool(scans))
        m = world.model
        dt_phys = float(m.opt.timestep)
        if p.physics_timestep is not None and abs(p.physics_timestep - dt_phys) > 1e-12:
            raise ConfigError(f"physics_timestep {p.physics_timestep:g} s differs from the world's {dt_phys:g} s; "
                              "build the SimWorld with physics_timestep= (it owns the model)")
        ratio = 1.0 / (p.controller_frequency * dt_phys)
        self.n_sub = int(round(ratio))
        if self.n_sub < 1 or abs(ratio - self.n_sub) > 1e-6:
            raise ConfigError(f"control period 1/{p.controller_frequency:g} s is not a whole number of physics "
                              f"steps of {dt_phys:g} s ({ratio:.4f}); choose controller_frequency so that "
                              "1 / (frequency x timestep) is an integer")
        self.dt_ctrl = self.n_sub * dt_phys
        self.guard = contact_guard(world.drive, world.reach_m, self.dt_ctrl)
        self.reach = max(CLEARANCE_REACH_M, 2.0 * self.guard)  # clearance measured out to here
        # reacting people may exceed their speed up to their model's cap
        self.actor_reach = self.guard + 2.0 * max((a.max_speed for a in world.actors), default=0.0) * self.dt_ctrl
        self._above_guard = math.nextafter(self.guard, math.inf)
        self._above_actor_reach = math.nextafter(self.actor_reach, math.inf)
        self.lidar_params = LidarParams(rate_hz=p.lidar_frequency, seed=p.seed)
        self._planner_params, self._controller_params = planner_params, controller_params
        self.metrics_params = metrics_params if metrics_params is not None else MetricsParams()
        self.data = None
        self._spare = data if data is not None and data.model is world.model else None
        self._spare_planner = planner

    # -- building the parts ------------------------------------------------------------------
    def _make_planner(self):
        from .planner import PlannerParams, make_planner

        pp, name = self._planner_params, self.params.planner
        if isinstance(pp, PlannerParams):   # typed, built at the edge (nav2_params.SimConfig)
            return make_planner(name, pp)
        names = {f.name for f in fields(PlannerParams)}
        values = {"max_cycles_factor": 4, **{k: v for k, v in (pp or {}).items() if k in names}}  # NavfnPlanner's
        return make_planner(name, **values)

    def _make_controller(self):
        p, cp = self.params, self._controller_params
        if cp is not None and not isinstance(cp, Mapping):
            return make_controller(p.controller, cp)   # the controller's params object
        values = dict(cp or {})
        values.setdefault("controller_frequency", p.controller_frequency)
        return make_controller(p.controller, values)

    # -- the episode -------------------------------------------------------------------------
    def reset(self, start, goal):
        """Place the robot at ``start``, see the start pose and plan to ``goal``; returns the
        result so far: ``no_plan`` (the episode is over) or running (status None)."""
        import mujoco

        from .sim import Costmaps, RunResult, _Odometry, check_pose_on_map

        self._wall0 = time.perf_counter()
        w, p = self.world, self.params
        self.start = start = tuple(float(v) for v in start)
        self.goal = goal = tuple(float(v) for v in goal)
        check_pose_on_map(w, start, "start")
        check_pose_on_map(w, goal, "goal")
        w.prepare_pool(self.dt_ctrl, ray_cutoff=self.lidar_params.cutoff if p.lidar else None)
        m, h = w.model, w.handles
        self.planner, self._spare_planner = self._spare_planner or self._make_planner(), None
        self.controller = controller = self._make_controller()
        # the controller server's goal checker: the one owner of the goal tolerances, read by the controller
        self.goal_checker = p.make_goal_checker()
        controller.goal_checker = self.goal_checker
        self.smoother = VelocitySmoother(p.velocity_smoother)
        cmp = p.local_costmap_costs or w.costmap.params    # the local cost map's footprint (approach zones)
        self.monitor = (CollisionMonitor(p.collision_monitor, monitor_footprint(cmp.footprint, cmp.robot_radius))
                        if p.collision_monitor is not None else None)
        self._monitor_action = "none"
        if self._spare is not None:
            data, self._spare = self._spare, None
            mujoco.mj_resetData(m, data)
        else:
            data = mujoco.MjData(m)
        self.data = data
        self.walkers = make_driver(w.actors, w.reach_m, period=self.dt_ctrl, world=w, seed=p.seed)
        self.walkers.period(0.0, start[:2])
        w.place_actors(data, self.walkers.positions(0.0))
        h.set_pose(m, data, *start)
        self.lidar = Lidar(m, self.lidar_params, scene=w.ray_scene) if p.lidar else None
        nav_p = p.navigator
        self.costmaps = costmaps = Costmaps(w, p) if nav_p.perception else None
        self._result = result = RunResult(status="no_plan", controller=p.controller)
        self._status: str | None = None
        self._people = bool(w.actors)
        # fed whole copies of mocap_pos each period (the cheapest read)
        self.recorder = MetricsRecorder([a.radius for a in w.actors], w.footprint, self.dt_ctrl, self.metrics_params,
                                        actor_rows=w.actor_mocap_ids)
        self.navigator = Navigator(planner=self.planner, controller=controller, goal=goal, params=nav_p,
                                   global_costmap=costmaps.global_cm if costmaps else None,
                                   local=costmaps.local if costmaps else None, static_costmap=w.costmap,
                                   progress=ProgressChecker(start[:2], checker=p.make_progress_checker()),
                                   replan_distance=p.replan_distance, max_replans=p.max_replans,
                                   reach_m=w.reach_m, on_event=self._nav_event,
                                   footprint=costmaps.footprint if costmaps else None)
        self._next_scan = 0.0
        self.last_scan = None
        if costmaps is not None or self.monitor is not None:  # the start pose seen before navigation starts
            self.last_scan = self.lidar.scan(data)
            self._next_scan += self.lidar.params.period
            if self.monitor is not None:
                self.monitor.add_scan(0.0, self.last_scan.points_world()[:, :2], start)
        if costmaps is not None:
            costmaps.add_scan(self.last_scan)
            costmaps.update(0.0, start)
        try:
            plan = self.navigator.start(0.0, start)
        except NoPathError as exc:
            result.message = str(exc)
            self.recorder.finish(0.0, start, (0.0, 0.0), data.mocap_pos.copy() if self._people else None)
            result.metrics = self.recorder.compute(status=result.status, plan_length_m=None)
            result.wall_time_s = time.perf_counter() - self._wall0
            self._emit(0.0, f"no plan: {exc}", "ERROR")
            self._status = "no_plan"
            self._done = True
            return result
        result.status = None
        result.planning_time_s = float(plan.planning_time_s)
        result.path_length_m = float(plan.path_length_m)
        result.plan_poses = self.navigator.poses
        speed = float(getattr(controller.params, "desired_linear_vel", w.drive.max_linear_speed))
        # with perception, detours round what the map does not hold and recoveries take time too
        self.max_time = p.max_time or ((3.0 * result.path_length_m / speed + 120.0) if nav_p.perception
                                       else (2.0 * result.path_length_m / speed + 30.0))
        self._enc_pos, self._enc_vel = h.encoder_pos_adr, h.encoder_vel_adr
        self.odom = (_Odometry(start, [data.sensordata[a] for a in self._enc_pos], w.drive)
                     if p.localization == "odometry" else None)
        self.goal_check = GoalChecker(goal, self.goal_checker, settle_timeout=p.goal_settle_timeout,
                                      settle_time=p.settle_time)
        self.collision_check = CollisionChecker(w)
        self.collisions = 0
        self.min_clear = math.inf
        self._clear_memo = ClearanceMemo()
        self.min_actor = math.inf
        self.steps = 0
        self._plan_seen = self.navigator.plan
        self._progress = ProgressChecker(start[:2], checker=p.make_progress_checker())
        self._done = False
        for o in list(self.observers):
            self._call(o, "start", self)
        self._sense()
        return result

    @property
    def done(self) -> bool:
        return self._done

    def step(self, command: tuple[float, float] | None = None) -> bool:
        """One control period; True once the episode has ended (then :meth:`result` is final).

        ``command``: (v, w) from outside (a learning agent) instead of the navigator's; then
        the goal checker ends the episode as soon as the robot is within tolerance, and the
        progress checker (as ``stuck``) and the time limit still apply."""
        if self._done or self.begin_step(command):
            return True
        self.physics()
        return self.end_step()

    # The three phases of :meth:`step`, for batched stepping (the Gymnasium vector environment
    # runs each phase over its N episodes in turn).
    def begin_step(self, command: tuple[float, float] | None = None) -> bool:
        """The period's decision: the command (or the end of the episode, then True), the wheels,
        the observers, the people's move and the collision pool's refill."""
        t, true_pose, pose, meas, clear, actor_d, scan = self._now
        if command is None:
            cmd = self._decide(t, pose, meas)
            if self._status is None:   # Nav2's command path: controller -> smoother -> collision monitor -> wheels
                cmd = self._smoothed(t, cmd, meas)
                if self.monitor is not None:
                    cmd = self._monitor(t, pose, cmd)
        else:
            cmd = self._external(t, pose, meas, command)
        if self._status is not None:
            return self._finish()
        w, data, h = self.world, self.data, self.world.handles
        lw, rw = w.drive.wheel_speeds(*cmd)
        ctrl = data.ctrl
        ctrl[h.wheel_actuators[0]] = lw
        ctrl[h.wheel_actuators[1]] = rw
        if self.observers:
            self._observe(t, true_pose, pose, cmd, meas, clear, scan)
        if self._people:
            v = meas[0]                # people see the robot as it moves (the measured speed)
            self.walkers.period(t, true_pose[:2], (v * math.cos(true_pose[2]), v * math.sin(true_pose[2])))
        if w.pool is not None:
            w.pool.update(data)  # slots hold every wall reachable before the next control step
        self._hit = None
        return False

    def physics(self) -> None:
        """Step the physics one control period. Farther than the guard from every wall and
        obstacle (and from every actor by its travel too) no point of the robot can touch one
        within the period, so it is stepped in one call and contacts are checked at its end
        (tipping onto the floor persists and is seen there); nearer, every step is checked, and
        actors within their reach are moved every step. Touches this episode's own model and data only."""
        import mujoco

        w, data, m = self.world, self.data, self.world.model
        if self.one_call():
            mujoco.mj_step(m, data, self.n_sub)
            self.stepped_one_call()
            return
        check = self.collision_check
        # an actor farther than its reach cannot touch the robot within the period: then the
        # actors move once, at its end (end_step), as in the one-call branch
        walkers, people = self.walkers, self._people and self._now[5] <= self.actor_reach
        for _ in range(self.n_sub):
            if people:
                w.place_actors(data, walkers.positions_array(float(data.time)))
            mujoco.mj_step(m, data)
            self.steps += 1
            self._hit = hit = check.check(data)
            if hit is not None:
                break

    def one_call(self) -> bool:
        """Whether this period's physics is stepped in one call (``n_sub`` steps of ``mj_step``, then
        :meth:`stepped_one_call`): farther than the guard from every solid and than their reach
        from every actor (:meth:`physics`)."""
        return self._now[4] > self.guard and self._now[5] > self.actor_reach

    def stepped_one_call(self) -> None:
        """After ``n_sub`` steps of ``mj_step`` on this episode's model and data in one call (here or
        in a batch of episodes): the step count and the contacts at its end."""
        self.steps += self.n_sub
        self._hit = self.collision_check.check(self.data)

    def end_step(self) -> bool:
        """The end of the period: the people where they are now, a contact ends the episode
        (True), else the next period's sensing."""
        w, data, hit = self.world, self.data, self._hit
        if self._people:
            w.place_actors(data, self.walkers.positions_array(float(data.time)))
        if hit is not None:
            r = self._result
            self.collisions += hit.count
            self._status = "collision"
            p = w.handles.pose(data)
            r.collision_part, r.collision_geom, r.collided_with = hit.part, hit.geom, hit.kind
            r.message = f"robot {hit.part} touched {hit.geom} at ({p[0]:.2f}, {p[1]:.2f}), t = {data.time:.2f} s"
            self._emit(float(data.time), r.message, "ERROR")
            return self._finish()
        self._sense()
        return False

    def _sense(self) -> None:
        """The start of a period: pose, speeds, clearance and actor distance, the scan when due
        and the cost maps that are due."""
        w, data, h = self.world, self.data, self.world.handles
        t = float(data.time)
        true_pose = h.pose(data)
        sensors = data.sensordata
        pose = self.odom.update([sensors[a] for a in self._enc_pos]) if self.odom is not None else true_pose
        meas = w.drive.twist(float(sensors[self._enc_vel[0]]), float(sensors[self._enc_vel[1]]))
        self.recorder.record(t, true_pose, meas, data.mocap_pos.copy() if self._people else None)
        # distances at or above the smallest so far and above the guard change nothing below
        clear = w.clearance(data, reach=self.reach, floor=max(self.min_clear, self._above_guard),
                            memo=self._clear_memo)
        self.min_clear = min(self.min_clear, clear)
        actor_d = w.actor_distance(data, floor=max(self.min_actor, self._above_actor_reach))
        self.min_actor = min(self.min_actor, actor_d)
        scan = None
        if self.lidar is not None and self.scans and t >= self._next_scan - 1e-9:
            scan = self.lidar.scan(data)
            self.last_scan = scan
            self._next_scan += self.lidar.params.period
            if self.costmaps is not None:
                self.costmaps.add_scan(scan)
            if self.monitor is not None:
                self.monitor.add_scan(t, _seen_from(scan.points_world()[:, :2], true_pose, pose), pose)
        if self.costmaps is not None:
            self.costmaps.update(t, pose)
        self._now = (t, true_pose, pose, meas, clear, actor_d, scan)

    @property
    def now(self):
        """The current period's sensed state: (t, true pose, pose, measured (v, w), clearance,
        actor distance, the scan taken this period or None)."""
        return self._now

    def expert_command(self) -> tuple[float, float]:
        """The navigator's command for the current period (Nav2's tree, the planner, the controller
        and the velocity smoother), for :meth:`step` ``(command=...)``: imitation and baselines. Call it at most
        once per period: the navigator's state advances."""
        t, _, pose, meas, _, _, _ = self._now
        dxy, _ = self.goal_check.errors(pose)
        return self._smoothed(t, self.navigator.command(t, pose, meas, dxy), meas)

    def _smoothed(self, t: float, cmd, meas) -> tuple[float, float]:
        """``cmd`` through the velocity smoother (its limits and feedback on the measured speeds)."""
        self.smoother.command(cmd, t)
        vx, _, wz = self.smoother.update(t, meas)
        return vx, wz

    def run(self, start, goal):
        """``reset`` then ``step`` until the end; the result."""
        self.reset(start, goal)
        while not self.step():
            pass
        return self.result()

    def result(self):
        return self._result

    # -- one period's parts ------------------------------------------------------------------
    def _decide(self, t: float, pose, meas) -> tuple[float, float]:
        """The goal checker and the navigator: the command, or the end of the episode."""
        gc, nav = self.goal_check, self.navigator
        if gc.arrived_at is not None:
            if gc.settled(t):
                self._status = "arrived"
            return (0.0, 0.0)
        dxy, dyaw = gc.errors(pose)
        # Within tolerance the controller may still be closing in and stopping;
        # the run is "arrived" once it has, or after goal_settle_timeout.
        if gc.update(t, pose, self.controller.goal_reached, meas, float(getattr(self.controller, "remaining_m", 0.0))):
            self.controller.notify_goal_reached()
            cmd = (0.0, 0.0)
            self._emit(t, f"goal reached: {dxy * 100:.1f} cm, {math.degrees(dyaw):.1f} deg", "INFO")
        elif gc.within_since is not None:
            # Nav2's controller server checks its goal checker before the progress checker each cycle and
            # succeeds when it accepts: the tree is done; only the controller brings the robot to rest
            cmd = nav.settle_command(t, pose, meas)
        else:
            cmd = nav.command(t, pose, meas, dxy)
            if nav.status is not None:
                self._status = nav.status
                self._result.message = nav.message
                return cmd
        if t >= self.max_time:
            self._status = "timeout"
            self._result.message = f"not at the goal after {self.max_time:.1f} s of simulated time"
        return cmd

    def _monitor(self, t: float, pose, cmd) -> tuple[float, float]:
        a = self.monitor.process(t, pose, *cmd)
        if a.action != self._monitor_action:    # Nav2 reports the monitor's state changes
            self._monitor_action = a.action
            text = (f"collision monitor: {a.action} ({a.zone.rsplit('.', 1)[-1]})" if a.action != "none"
                    else "collision monitor: no action")
            self._result.events.append([round(t, 6), "collision_monitor", text])
            self._emit(t, text, "WARN" if a.action != "none" else "INFO")
        return a.v, a.w

    def _external(self, t: float, pose, meas, command) -> tuple[float, float]:
        """An outside command (sent to the wheels as it is): arrival as soon as the goal checker
        holds, no progress ends the episode as ``stuck``, and the time limit."""
        if self.goal_check.update(t, pose, True, meas, 0.0):
            self._status = "arrived"
        elif self._progress.update(t, pose):
            self._status = "stuck"
            self._result.message = (f"no progress: moved less than {self._progress.radius:g} m in "
                                    f"{self._progress.allowance:g} s")
        elif t >= self.max_time:
            self._status = "timeout"
            self._result.message = f"not at the goal after {self.max_time:.1f} s of simulated time"
        return command

    def _observe(self, t, true_pose, pose, cmd, meas, clear, scan) -> None:
        nav, w = self.navigator, self.world
        changed = nav.plan is not self._plan_seen
        self._plan_seen = nav.plan
        c = self.controller
        snap = Snapshot(t=t, true_pose=true_pose, pose=pose, cmd=cmd, meas=meas, clearance=clear,
                        cross_track_error=float(c.cross_track_error), carrot=getattr(c, "carrot", None),
                        candidates=getattr(c, "candidates", None),
                        plan_poses=nav.poses, replan_index=nav.replans, plan_changed=changed, scan=scan,
                        actors_xy=self.walkers.positions(t) if w.actors else (),
                        actor_radii=[a.radius for a in w.actors], costmaps=self.costmaps,
                        remaining_m=float(getattr(c, "remaining_m", 0.0)), data=self.data)
        for o in list(self.observers):
            self._call(o, "period", snap)

    # -- events, observers, the end ----------------------------------------------------------
    def _nav_event(self, t: float, kind: str, text: str) -> None:
        self._result.events.append([round(t, 6), kind, text])
        level = "ERROR" if kind == "aborted" else "WARN" if kind != "replan" or not self.params.navigator.perception \
            else "INFO"
        self._emit(t, text, level)

    def _emit(self, t: float, text: str, level: str) -> None:
        for o in list(self.observers):
            self._call(o, "event", t, text, level)

    def _call(self, o, what: str, *args) -> None:
        from .errors import InputError

        try:
            getattr(o, what)(*args)
        except InputError as exc:  # a failing output must not cost the run: report it after
            self._result.output_errors.append(exc)
            self.observers.remove(o)

    def _finish(self) -> bool:
        w, data, r, nav = self.world, self.data, self._result, self.navigator
        final = w.handles.pose(data)
        enc = self._enc_vel
        self.recorder.finish(float(data.time), final, w.drive.twist(float(data.sensordata[enc[0]]),
                                                                    float(data.sensordata[enc[1]])),
                             data.mocap_pos.copy() if self._people else None)
        r.status = self._status
        r.collisions = self.collisions
        r.sim_time_s = float(data.time)
        r.physics_steps = self.steps
        hit_actor = (int(r.collision_geom[len(ACTOR_PREFIX):])
                     if r.status == "collision" and r.collided_with == "actor" else None)
        r.metrics = self.recorder.compute(status=r.status, plan_length_m=r.path_length_m,
                                          time_to_goal_s=self.goal_check.arrived_at, contact_actor=hit_actor)
        r.travelled_m = r.metrics["travelled_m"]
        goal = self.goal
        r.final_position_error_m = math.hypot(goal[0] - final[0], goal[1] - final[1])
        r.final_yaw_error_rad = abs(angle_diff(goal[2], final[2]))
        r.min_clearance_m = float(self.min_clear) if self.min_clear < self.reach else math.nan
        r.min_actor_distance_m = float(self.min_actor) if w.actors else math.nan
        r.replans = nav.replans
        r.plans = nav.plans
        r.planning_time_total_s = nav.planning_time_total_s
        r.recoveries = len(nav.recoveries)
        r.recovery_kinds = {k: nav.recoveries.count(k) for k in sorted(set(nav.recoveries))}
        cte = nav.cross_track
        r.cross_track = np.asarray(cte)
        if cte:
            r.cross_track_error_median_m = float(np.median(cte))
            r.cross_track_error_p95_m = float(np.percentile(cte, 95))
        r.trajectory = np.ascontiguousarray(self.recorder.table()[:, :4])
        for o in list(self.observers):
            self._call(o, "finish", self, r)
        r.wall_time_s = time.perf_counter() - self._wall0
        r.real_time_factor = r.sim_time_s / r.wall_time_s if r.wall_time_s > 0 else 0.0
        self._done = True
        return True


@dataclass(frozen=True, eq=False)
class Setup:
    """A scenario made ready to run: its world (with the scenario's obstacles and actors), the
    goal the planner drives to (NavFn's ``tolerance`` may move it) and every part's parameters
    (``config``, a :class:`gpp_sim.nav.nav2_params.SimConfig`). The one run sequence of
    ``gpp-sim run``, ``batch``, the real-map suite and the Gymnasium environment."""

    scenario: Any
    config: Any
    world: Any
    goal: tuple[float, float, float]

    def episode(self, *, observers: Sequence[Observer] = (), params=None, scans: bool | None = None,
                data=None, planner=None) -> Episode:
        c = self.config
        return Episode(self.world, params=params if params is not None else c.sim,
                       planner_params=c.closed_loop_planner_params(), controller_params=c.controller.params,
                       observers=observers, scans=scans, data=data, planner=planner)


def setup(scenario, config, *, world=None, resolution: float | None = None, on_stage=None) -> Setup:
    """Load the scenario's map (or take ``world``, a SimWorld of it without the scenario's
    things), check the start and goal on it, build the world with the scenario's obstacles and
    actors, and place the goal as the planner server does. ``on_stage(text)`` hears the slow
    steps (for progress lines)."""
    from types import SimpleNamespace

    from .nav.goal_tolerance import planner_goal
    from .map.map_edit import load_map
    from .sim import SimWorld, check_pose_on_map

    s = scenario
    if world is None:
        occ = load_map(s.map, s.map_edit, resolution=resolution, where=f"scenario {s.id!r}: map_edit")
        on_map = SimpleNamespace(occ=occ)     # poses checked before the world is built
        check_pose_on_map(on_map, s.start, "start")
        if config.planner.tolerance <= 0:
            check_pose_on_map(on_map, s.goal, "goal")
        if on_stage is not None:
            on_stage(f"building the MuJoCo world of {s.map}")
        world = SimWorld(occ, costmap_params=config.global_costmap, world_params=config.world,
                         physics_timestep=config.sim.physics_timestep, pool_params=config.pool)
    world = world.with_scene(s.obstacles, s.actors)
    check_pose_on_map(world, s.start, "start")
    goal = planner_goal(world.planning_costmap(config.sim.navigator.perception), config.planner, s.start, s.goal)
    check_pose_on_map(world, goal, "goal")
    return Setup(s, config, world, tuple(float(v) for v in goal))
