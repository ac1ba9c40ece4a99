"""Observers of an episode (:class:`gpp_sim.episode.Observer`): the rerun recording, the video and
the progress line. Each turns the episode's snapshots into its output and never changes the run."""

from __future__ import annotations

import math
from typing import Callable


from ..episode import Episode, Snapshot


class RerunObserver:
    """Logs an episode to a :class:`gpp_sim.observers.rerun_log.RerunLogger` (the caller closes it)."""

    wants_scans = True

    def __init__(self, logger):
        self.logger = logger

    def start(self, ep: Episode) -> None:
        lg, w, nav = self.logger, ep.world, ep.navigator
        s, g = ep.start, ep.goal
        lg.log_static(w.occ, w.costmap, w.drive.footprint)
        lg.log_event(0.0, f"start ({s[0]:.2f}, {s[1]:.2f}) -> goal ({g[0]:.2f}, {g[1]:.2f}), "
                          f"plan {len(nav.poses)} poses, {ep.result().path_length_m:.2f} m")
        lg.log_plan(0.0, nav.poses, replan_index=0)
        lg.log_scene(w.obstacles)

    def period(self, s: Snapshot) -> None:
        lg = self.logger
        if s.plan_changed:
            lg.log_plan(s.t, s.plan_poses, replan_index=s.replan_index)
        lg.log_state(s.t, pose=s.true_pose, cmd=s.cmd, meas=s.meas, cross_track_error=s.cross_track_error,
                     clearance=s.clearance, carrot=s.carrot)
        if s.candidates is not None:
            lg.log_candidates(s.t, *s.candidates)
        if s.scan is not None:
            lg.log_scan(s.t, pose=s.true_pose, angles=s.scan.angles, ranges=s.scan.ranges)
        if s.actors_xy:
            lg.log_actors(s.t, s.actors_xy, s.actor_radii)
        if s.costmaps is not None and s.scan is not None:
            lg.log_costmaps(s.t, s.costmaps.global_cm, s.costmaps.local)

    def event(self, t: float, text: str, level: str) -> None:
        self.logger.log_event(t, text, level=level)

    def finish(self, ep: Episode, result) -> None:
        if result.status != "collision":   # a collision was logged as it happened
            self.logger.log_event(result.sim_time_s, f"run ended: {result.status}",
                                  level="INFO" if result.status == "arrived" else "WARN")


class VideoObserver:
    """Feeds a :class:`gpp_sim.observers.video.VideoRecorder` at its frame times and finishes it with the
    final state (frames due before it that no period reached are rendered from it)."""

    wants_scans = False

    def __init__(self, video, *, trail_step_m: float = 0.02):
        self.video = video
        self.trail_step_m = trail_step_m
        self.trail: list[tuple[float, float]] = []

    def start(self, ep: Episode) -> None:
        self.world = ep.world
        self.trail = [ep.start[:2]]

    def period(self, s: Snapshot) -> None:
        if not self.video.due(s.t):
            return
        x, y = s.true_pose[:2]
        if math.hypot(x - self.trail[-1][0], y - self.trail[-1][1]) > self.trail_step_m:
            self.trail.append((x, y))
        self.video.capture(self.world.render_data(s.data), plan_xy=s.plan_poses[:, :2], trail_xy=self.trail)

    def event(self, t: float, text: str, level: str) -> None:
        pass

    def finish(self, ep: Episode, result) -> None:
        final = ep.world.handles.pose(ep.data)
        self.video.close(final_data=ep.world.render_data(ep.data), plan_xy=ep.navigator.poses[:, :2],
                         trail_xy=self.trail + [final[:2]])


class ProgressObserver:
    """Calls ``on_progress(sim_time, remaining_m)`` once per control period."""

    wants_scans = False

    def __init__(self, on_progress: Callable[[float, float], None]):
        self.on_progress = on_progress

    def start(self, ep: Episode) -> None:
        pass

    def period(self, s: Snapshot) -> None:
        self.on_progress(s.t, s.remaining_m)

    def event(self, t: float, text: str, level: str) -> None:
        pass

    def finish(self, ep: Episode, result) -> None:
        pass
