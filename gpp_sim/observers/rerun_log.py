"""Closed-loop runs logged to rerun (a ``.rrd`` file and/or a running viewer).

One explicit ``rr.RecordingStream`` per logger (no global recording, so batch
workers stay independent); one timeline, ``sim_time`` (a duration in seconds);
the ``log_time`` timeline is switched off so files depend on the run only.

Entity layout (constants below; tests and users' notebooks rely on it):

- ``world/map``, ``world/costmap``: the occupancy grid and the cost map as one
  ``rr.GridMap`` each (static), placed with the map origin and resolution. The
  viewer draws image row 0 at the *top* (highest y) of the grid, so the
  bottom-up rows of :class:`gpp_sim.map.maps.OccupancyMap` are flipped when logged.
- ``world/plan``: the current global plan (line strip); ``world/plans/<k>``:
  every plan, replan ``k`` kept under its own entity.
- ``world/robot``: the robot pose (``rr.Transform3D``); ``world/robot/footprint``
  (closed line strip) and ``world/robot/body`` (box) live in the robot frame.
- ``world/trajectory/<j>``: the travelled path, in line strips of at most
  ``trajectory_chunk_points`` points (each chunk starts at the previous one's end),
  so the file grows linearly with the run, not quadratically; a chunk gets a new row
  every ``trajectory_row_points`` points, so the trail grows with the time cursor.
- ``world/scan``: lidar hit points in the world frame; ``world/carrot``: the
  pure-pursuit look-ahead point (empty when there is none).
- ``world/candidates/rollouts`` (thin grey line strips) and ``world/candidates/chosen``
  (one highlighted strip): a sampling controller's scored trajectories and the one it
  took (DWB, MPPI), at ``candidates_rate_hz``.
- ``plots/linear_velocity`` and ``plots/angular_velocity`` ([cmd, meas] per row),
  ``plots/cross_track_error``, ``plots/clearance``: time series.
- ``world/actors``: the actors (points of their radius); ``world/actors/space``: round each,
  the edges of its intimate and personal space (closed line strips, per actor first the
  intimate ring, then the personal one): the points ``INTIMATE_SPACE_M`` (0.45 m) and
  ``PERSONAL_SPACE_M`` (1.2 m) from its disc, as the run's metrics measure them
  (:mod:`gpp_sim.metrics`), i.e. circles of radius + 0.45 m and radius + 1.2 m.
- ``events``: text log (start, replan, collision, arrival).

Why batching: a single ``rec.log`` costs 30-100 us, which at 10 Hz x 8 entities is
of the order of the physics itself. State rows and scans are therefore buffered
and sent with ``send_columns`` once per ``flush_period_s`` of *wall* time (and on
:meth:`RerunLogger.close`), so the cost is a small fixed share of the run's wall time
however fast the simulation runs and a live viewer still updates steadily; plans
and events, which are rare, go out at once.
"""

from __future__ import annotations

import math
import os
import socket
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence
from urllib.parse import urlsplit

import numpy as np

from ..config import check_output_file
from ..errors import ConfigError
from ..metrics import INTIMATE_SPACE_M, PERSONAL_SPACE_M

if TYPE_CHECKING:  # pragma: no cover
    from ..map.costmap import Costmap
    from ..map.maps import OccupancyMap

TIMELINE = "sim_time"
MAP = "world/map"
COSTMAP = "world/costmap"
PLAN = "world/plan"
PLANS = "world/plans"
ROBOT = "world/robot"
FOOTPRINT = "world/robot/footprint"
BODY = "world/robot/body"
TRAJECTORY = "world/trajectory"
SCAN = "world/scan"
CARROT = "world/carrot"
CANDIDATES = "world/candidates/rollouts"
CHOSEN = "world/candidates/chosen"
OBSTACLES = "world/obstacles"
ACTORS = "world/actors"
ACTOR_SPACE = "world/actors/space"
LOCAL_COSTMAP = "world/local_costmap"
MARKS = "world/marks"
LINEAR_VELOCITY = "plots/linear_velocity"
ANGULAR_VELOCITY = "plots/angular_velocity"
CROSS_TRACK_ERROR = "plots/cross_track_error"
CLEARANCE = "plots/clearance"
EVENTS = "events"
TRAIL_RGB = (230, 50, 50)
SPACE_RGB = ((230, 60, 60), (240, 180, 40))   # intimate, personal space rings
RING_SEGMENTS = 48
LEVELS = {"CRITICAL": "CRITICAL", "ERROR": "ERROR", "WARN": "WARN", "WARNING": "WARN",
          "INFO": "INFO", "DEBUG": "DEBUG", "TRACE": "TRACE"}


def _positive(name: str, value, *, allow_inf: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 and not math.isnan(value)
    if ok and not allow_inf and math.isinf(value):
        ok = False
    if not ok:
        raise ConfigError(f"rerun {name} must be a number > 0{' (inf: every call)' if allow_inf else ''}, "
                          f"got {value!r}")


@dataclass(frozen=True)
class RerunParams:
    """Thinning and look of a run's rerun log.

    ``state_rate_hz``: pose and time-series rows per simulated second (``inf``: every
    ``log_state`` call); ``scan_rate_hz``: lidar scans kept per second (the LDS-01
    turns at 5 Hz); ``scan_stride``: keep every k-th ray; ``trajectory_min_step_m``:
    a trajectory point is added once the robot moved this far from the last one;
    ``trajectory_row_points``: trajectory points between the rows of a chunk;
    ``flush_period_s``: wall-clock seconds between batched sends (0: send at every
    call); ``max_buffered_rows``: send earlier when this many rows are waiting;
    ``lidar_offset``: scan origin (x, y, z) in the robot frame (the LDS-01 sits
    0.032 m behind the axle, 0.182 m up); ``robot_height``: height of the body box
    drawn on the footprint; ``candidates_rate_hz``: controller candidate sets kept per
    second (hundreds of strips each).
    """

    state_rate_hz: float = 10.0
    scan_rate_hz: float = 5.0
    scan_stride: int = 1
    trajectory_min_step_m: float = 0.02
    trajectory_chunk_points: int = 64
    trajectory_row_points: int = 8
    flush_period_s: float = 1.0
    max_buffered_rows: int = 20000
    keep_replans: bool = True
    lidar_offset: tuple[float, float, float] = (-0.032, 0.0, 0.182)
    robot_height: float = 0.192
    costmap_opacity: float = 0.6
    local_costmap_rate_hz: float = 1.0
    global_costmap_period_s: float = 5.0
    candidates_rate_hz: float = 2.0

    def __post_init__(self) -> None:
        _positive("state_rate_hz", self.state_rate_hz, allow_inf=True)
        _positive("scan_rate_hz", self.scan_rate_hz, allow_inf=True)
        for key, low in (("scan_stride", 1), ("trajectory_chunk_points", 2), ("trajectory_row_points", 1),
                         ("max_buffered_rows", 1)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ConfigError(f"rerun {key} must be an integer >= {low}, got {v!r}")
        for key in ("trajectory_min_step_m", "flush_period_s"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"rerun {key} must be a finite number >= 0, got {v!r}")
        if len(self.lidar_offset) != 3 or not all(math.isfinite(float(v)) for v in self.lidar_offset):
            raise ConfigError(f"rerun lidar_offset must be three finite numbers (x, y, z), got {self.lidar_offset!r}")
        _positive("robot_height", self.robot_height)
        _positive("local_costmap_rate_hz", self.local_costmap_rate_hz, allow_inf=True)
        _positive("candidates_rate_hz", self.candidates_rate_hz, allow_inf=True)
        _positive("global_costmap_period_s", self.global_costmap_period_s)
        if not 0.0 <= self.costmap_opacity <= 1.0:
            raise ConfigError(f"rerun costmap_opacity must lie in [0, 1], got {self.costmap_opacity!r}")


def check_rrd_path(path: str | os.PathLike) -> Path:
    """The ``.rrd`` output path (the viewer recognises recordings by the suffix), or a ConfigError."""
    return check_output_file(path, suffixes=(".rrd",), what="rerun recording", example="run.rrd")


def grpc_url(address: str) -> str:
    """Viewer address -> rerun gRPC URL: a port, ``host:port`` or a full ``rerun+http://.../proxy`` URL."""
    a = str(address).strip()
    if a.isdigit():
        a = f"127.0.0.1:{a}"
    if "://" not in a:
        a = f"rerun+http://{a}/proxy"
    scheme = a.split("://", 1)[0]
    if scheme not in ("rerun", "rerun+http", "rerun+https") or not a.rstrip("/").endswith("/proxy"):
        raise ConfigError(f"rerun viewer address {address!r}: give a port (9876), host:port, or a URL "
                          "rerun+http://HOST:PORT/proxy")
    return a


def check_viewer(url: str, *, timeout: float = 2.0) -> None:
    """ConfigError unless something accepts TCP connections at the viewer URL's host and port."""
    parts = urlsplit(url)
    host = parts.hostname or "127.0.0.1"
    try:
        port = parts.port or 9876
    except ValueError:
        raise ConfigError(f"rerun viewer address {url!r} has an invalid port") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise ConfigError(f"no rerun viewer is listening at {url} ({exc.strerror or exc}); start one with "
                          f"`rerun --port {port}` (or `rerun --serve-grpc --port {port}`) first") from None


def _yaw_quat(yaw) -> np.ndarray:
    """(x, y, z, w) quaternions of rotations about +z (rerun's order)."""
    h = 0.5 * np.asarray(yaw, dtype=np.float64)
    out = np.zeros(h.shape + (4,))
    out[..., 2] = np.sin(h)
    out[..., 3] = np.cos(h)
    return out


def _f(v) -> float:
    """Float for a time series; non-finite (e.g. clearance with nothing in range) -> NaN."""
    if v is None:
        return math.nan
    v = float(v)
    return v if math.isfinite(v) else math.nan


def _micro(times) -> np.ndarray:
    """Times in whole microseconds: readers convert the timeline to datetime.timedelta, and
    simulated times such as 1.0999999999 s would not convert."""
    return np.rint(np.asarray(times, dtype=np.float64) * 1e6).astype(np.int64).astype("timedelta64[us]")


class RerunLogger:
    """Logs one closed-loop run; see the module docstring for the entity layout.

    ``rrd_path`` saves to a file (headless), ``connect`` streams to a running
    viewer (a port, ``host:port`` or ``rerun+http://HOST:PORT/proxy``); both may be
    given. Raises ConfigError at construction when the file cannot be written or
    nothing listens at the viewer address; a viewer lost during the run only gets a
    RuntimeWarning at :meth:`close` (the file is still finished).
    """

    def __init__(self, *, rrd_path: str | os.PathLike | None = None, connect: str | None = None,
                 application_id: str = "gpp_sim", recording_name: str | None = None,
                 params: RerunParams = RerunParams()):
        import rerun as rr

        if rrd_path is None and connect is None:
            raise ConfigError("rerun logging needs an output: rrd_path (a .rrd file) and/or connect (a viewer)")
        self.params = params
        self.rrd_path = check_rrd_path(rrd_path) if rrd_path is not None else None
        self.url = grpc_url(connect) if connect is not None else None
        if self.url is not None:
            check_viewer(self.url)
        self._rr = rr
        rec = rr.RecordingStream(application_id)
        sinks = []
        if self.rrd_path is not None:
            sinks.append(rr.FileSink(str(self.rrd_path)))
        if self.url is not None:
            sinks.append(rr.GrpcSink(self.url))
        try:
            rec.set_sinks(*sinks)
        except (OSError, ValueError, RuntimeError) as exc:
            raise ConfigError(f"{self.rrd_path or self.url}: cannot open the rerun output ({exc})") from None
        rec.set_log_time_enabled(False)
        if recording_name:
            rec.send_recording_name(recording_name)
        self._rec = rec
        self._closed = False
        p = params
        self._state_period = 0.0 if math.isinf(p.state_rate_hz) else 1.0 / p.state_rate_hz
        self._scan_period = 0.0 if math.isinf(p.scan_rate_hz) else 1.0 / p.scan_rate_hz
        self._next_state = -math.inf
        self._next_scan = -math.inf
        self._next_actor = -math.inf   # actors, local cost map and marks, global cost map: their own rates
        self._next_local = -math.inf
        self._next_candidates = -math.inf
        self._next_global = 0.0
        self._global_seen = None
        self._marks = None             # (the global cost map snapshot the marks were found in, their points)
        self._last_flush = time.perf_counter()
        self._offset = np.asarray(p.lidar_offset, dtype=np.float64)
        self._clear_buffers()
        # trajectory: points of the open chunk, its index, the point count at its last row, and the rows
        # (chunk, time, point count) not sent yet, with the points of each chunk they refer to
        self._traj: list[tuple[float, float]] = []
        self._traj_chunk = 0
        self._traj_row_n = 0
        self._traj_t = 0.0
        self._traj_rows: list[tuple[int, float, int]] = []
        self._traj_chunks: dict[int, list[tuple[float, float]]] = {}
        self._static_logged = False
        self._scan_key = None
        self.rows_logged = 0
        self.scans_logged = 0

    # ------------------------------------------------------------ context manager
    def __enter__(self) -> "RerunLogger":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ helpers
    def _clear_buffers(self) -> None:
        self._t: list[float] = []
        self._pose: list[tuple[float, float, float]] = []
        self._vel: list[tuple[float, float, float, float]] = []
        self._cte: list[float] = []
        self._clear: list[float] = []
        self._carrot: list[tuple[float, float]] = []
        self._carrot_len: list[int] = []
        self._scan_t: list[float] = []
        self._scan_pose: list[tuple[float, float, float]] = []
        self._scan_r: list[np.ndarray] = []

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("RerunLogger is closed")

    def _time(self, t: float) -> None:
        # whole microseconds: the viewer and readers convert to datetime.timedelta
        self._rec.set_time(TIMELINE, duration=_micro(float(t))[()])

    def _flush_due(self) -> None:
        now = time.perf_counter()
        if (now - self._last_flush >= self.params.flush_period_s
                or max(len(self._t), len(self._scan_t)) >= self.params.max_buffered_rows):
            self.flush()
            self._last_flush = now

    # ------------------------------------------------------------ static scene
    def _grid(self, values: np.ndarray, frame, colormap, *, z: float, opacity: float | None, order: float):
        rr = self._rr
        img = np.ascontiguousarray(np.flipud(values))  # viewer: row 0 at the top (highest y)
        h, w = img.shape
        return rr.GridMap(
            data=img.tobytes(),
            format=rr.components.ImageFormat(width=w, height=h, color_model="L", channel_datatype="U8"),
            cell_size=float(frame.resolution),
            translation=[float(frame.origin_x), float(frame.origin_y), z],
            colormap=colormap, opacity=opacity, draw_order=order)

    def log_static(self, occ: "OccupancyMap | None", costmap: "Costmap | None",
                   footprint: Sequence[Sequence[float]]) -> None:
        """Map and cost-map layers, the robot's footprint and body, and the blueprint."""
        self._check_open()
        rr = self._rr
        rec = self._rec
        frame = None
        if occ is not None:
            data = np.asarray(occ.data)
            if data.ndim != 2:
                raise ConfigError("occupancy map data must be 2-D")
            # int8 -1 / 0..100 as uint8: -1 -> 255, which the RViz map colour map shows as unknown
            rec.log(MAP, self._grid(data.astype(np.int8).view(np.uint8), occ.frame, rr.components.Colormap.RvizMap,
                                    z=0.0, opacity=None, order=0.0), static=True)
            frame = occ.frame
        if costmap is not None:
            cost = np.asarray(costmap.cost, dtype=np.uint8)
            rec.log(COSTMAP, self._grid(cost, costmap.frame, rr.components.Colormap.RvizCostmap, z=0.002,
                                        opacity=self.params.costmap_opacity, order=1.0), static=True)
            frame = frame or costmap.frame
        fp = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
        if len(fp) < 3:
            raise ConfigError(f"footprint needs at least 3 (x, y) points, got {len(fp)}")
        ring = np.vstack([fp, fp[:1]])
        z = 0.005
        rec.log(FOOTPRINT, rr.LineStrips3D([np.column_stack([ring, np.full(len(ring), z)])],
                                           colors=[[255, 140, 0]], radii=0.006), static=True)
        lo, hi = fp.min(axis=0), fp.max(axis=0)
        hz = self.params.robot_height
        rec.log(BODY, rr.Boxes3D(mins=[[lo[0], lo[1], 0.0]], sizes=[[hi[0] - lo[0], hi[1] - lo[1], hz]],
                                 colors=[[40, 40, 40, 160]], fill_mode="solid"), static=True)
        rec.log(f"{ROBOT}/heading", rr.Arrows3D(origins=[[0.0, 0.0, hz + 0.01]], vectors=[[0.2, 0.0, 0.0]],
                                               colors=[[255, 140, 0]]), static=True)
        # styles of the batched entities, logged once (static components join the temporal positions)
        rec.log(SCAN, rr.Points3D.from_fields(colors=[[255, 60, 200]], radii=[0.012]), static=True)
        rec.log(CARROT, rr.Points3D.from_fields(colors=[[0, 200, 80]], radii=[0.03]), static=True)
        rec.log(LINEAR_VELOCITY, rr.SeriesLines(names=["cmd v (m/s)", "measured v (m/s)"]), static=True)
        rec.log(ANGULAR_VELOCITY, rr.SeriesLines(names=["cmd w (rad/s)", "measured w (rad/s)"]), static=True)
        rec.log(CROSS_TRACK_ERROR, rr.SeriesLines(names="cross-track error (m)"), static=True)
        rec.log(CLEARANCE, rr.SeriesLines(names="clearance (m)"), static=True)
        rec.send_blueprint(self.blueprint(frame))
        self._static_logged = True

    def blueprint(self, frame=None):
        """Map view (3D, looking down on the map) beside velocity, error and event panels."""
        import rerun.blueprint as rrb

        eye = None
        if frame is not None:
            wx, wy = frame.size_m
            cx, cy = frame.origin_x + 0.5 * wx, frame.origin_y + 0.5 * wy
            eye = rrb.EyeControls3D(position=[cx, cy - 0.35 * max(wx, wy), 0.9 * max(wx, wy)],
                                    look_target=[cx, cy, 0.0], eye_up=[0.0, 0.0, 1.0])
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(name="Map", origin="/world", eye_controls=eye),
                rrb.Vertical(
                    rrb.TimeSeriesView(name="Linear velocity", origin=f"/{LINEAR_VELOCITY}"),
                    rrb.TimeSeriesView(name="Angular velocity", origin=f"/{ANGULAR_VELOCITY}"),
                    rrb.TimeSeriesView(name="Cross-track error and clearance",
                                       contents=[f"/{CROSS_TRACK_ERROR}", f"/{CLEARANCE}"]),
                    rrb.TextLogView(name="Events", origin=f"/{EVENTS}"),
                ),
                column_shares=[3, 2],
            ),
            rrb.TimePanel(timeline=TIMELINE),
            collapse_panels=False,
        )

    # ------------------------------------------------------------ per-run data
    def log_plan(self, t: float, poses: np.ndarray, *, replan_index: int) -> None:
        """A (re)plan: ``world/plan`` shows the latest, ``world/plans/<replan_index>`` keeps each."""
        self._check_open()
        rr = self._rr
        p = np.asarray(poses, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] < 2:
            raise ConfigError(f"plan poses must be an N x 3 array (x, y, yaw), got shape {p.shape}")
        strip = np.column_stack([p[:, 0], p[:, 1], np.full(len(p), 0.01)]).astype(np.float32)
        self._time(t)
        self._rec.log(PLAN, rr.LineStrips3D([strip], colors=[[30, 120, 255]], radii=0.012))
        if self.params.keep_replans:
            self._rec.log(f"{PLANS}/{int(replan_index)}",
                          rr.LineStrips3D([strip], colors=[[120, 160, 220]], radii=0.006))

    def log_state(self, t: float, *, pose, cmd, meas, cross_track_error, clearance, carrot) -> None:
        """Robot pose, commanded / measured (v, w), cross-track error, clearance and carrot at ``t``."""
        self._check_open()
        t = float(t)
        x, y, yaw = (float(v) for v in pose)
        p = self.params
        last = self._traj[-1] if self._traj else None
        if last is None or math.hypot(x - last[0], y - last[1]) >= p.trajectory_min_step_m:
            self._traj.append((x, y))
            self._traj_t = t
            n = len(self._traj)
            if n >= p.trajectory_chunk_points:
                self._traj_row()
                self._traj = [self._traj[-1]]   # the next chunk starts where this one ends
                self._traj_chunk += 1
                self._traj_row_n = 1
            elif n - self._traj_row_n >= p.trajectory_row_points:
                self._traj_row()
        if t < self._next_state - 1e-9:
            return
        self._next_state = (math.floor(t / self._state_period + 1e-9) + 1) * self._state_period \
            if self._state_period > 0 else t
        cv, cw = (None, None) if cmd is None else cmd
        mv, mw = (None, None) if meas is None else meas
        self._t.append(t)
        self._pose.append((x, y, yaw))
        self._vel.append((_f(cv), _f(mv), _f(cw), _f(mw)))
        self._cte.append(_f(cross_track_error))
        self._clear.append(_f(clearance))
        if carrot is None:
            self._carrot_len.append(0)
        else:
            self._carrot.append((float(carrot[0]), float(carrot[1])))
            self._carrot_len.append(1)
        self.rows_logged += 1
        self._flush_due()

    def log_scan(self, t: float, *, pose, angles: np.ndarray, ranges: np.ndarray) -> None:
        """Lidar returns as world points; ``inf`` / ``nan`` ranges (no return) are skipped."""
        self._check_open()
        t = float(t)
        if t < self._next_scan - 1e-9:
            return
        self._next_scan = (math.floor(t / self._scan_period + 1e-9) + 1) * self._scan_period \
            if self._scan_period > 0 else t
        s = self.params.scan_stride
        a = np.asarray(angles, dtype=np.float64)
        if a.ndim != 1 or np.ndim(ranges) != 1 or len(a) != len(ranges):
            raise ConfigError(f"scan angles and ranges differ in length ({a.shape} vs {np.shape(ranges)})")
        key = self._scan_key
        if key is None or (key[0] is not angles and not (key[1].shape == a.shape and np.array_equal(key[1], a))):
            if self._scan_t:
                self._send_scans()  # the buffered scans used the previous angles
            a_s = a[::s]
            self._scan_key = (angles, a.copy(), np.cos(a_s), np.sin(a_s))
        # points are computed at send time, for all buffered scans at once
        self._scan_t.append(t)
        self._scan_pose.append(tuple(float(v) for v in pose[:3]))
        self._scan_r.append(np.array(ranges, dtype=np.float64)[::s])
        self.scans_logged += 1
        self._flush_due()

    def log_scene(self, obstacles) -> None:
        """Obstacles that are not in the map, as outlines (static)."""
        self._check_open()
        if not obstacles:
            return
        strips = []
        for o in obstacles:
            ring = np.vstack([o.polygon(), o.polygon()[:1]])
            strips.append(np.column_stack([ring, np.full(len(ring), 0.02)]).astype(np.float32))
        self._rec.log(OBSTACLES, self._rr.LineStrips3D(strips, colors=[[230, 120, 20]], radii=0.015), static=True)

    def log_actors(self, t: float, positions, radii) -> None:
        """Actors (people, carts) at ``t``, at the state rate."""
        self._check_open()
        if t < self._next_actor - 1e-9:
            return
        self._next_actor = t + (self._state_period or 0.0)
        self._time(t)
        xy = np.asarray(positions, dtype=np.float32).reshape(-1, 2)
        self._rec.log(ACTORS, self._rr.Points3D(np.column_stack([xy, np.full(len(xy), 0.3)]),
                                                radii=np.asarray(radii, dtype=np.float32), colors=[[40, 150, 230]]))
        a = np.linspace(0.0, 2.0 * math.pi, RING_SEGMENTS + 1)
        a[-1] = 0.0   # closed exactly
        unit = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
        strips = [np.float32(unit * (r + zone) + (x, y, 0.01)) for (x, y), r in zip(xy.tolist(), radii)
                  for zone in (INTIMATE_SPACE_M, PERSONAL_SPACE_M)]
        self._rec.log(ACTOR_SPACE, self._rr.LineStrips3D(strips, colors=list(SPACE_RGB) * len(xy), radii=0.008))

    def log_candidates(self, t: float, rollouts_xy, chosen_xy) -> None:
        """A controller's candidate trajectories ((k, n, 2), map frame) as thin grey strips and
        the chosen one ((n, 2)) highlighted, at ``candidates_rate_hz``."""
        self._check_open()
        p = self.params
        if t < self._next_candidates - 1e-9:
            return
        roll = np.asarray(rollouts_xy, dtype=np.float32)
        chosen = np.asarray(chosen_xy, dtype=np.float32)
        if roll.ndim != 3 or roll.shape[-1] != 2 or chosen.ndim != 2 or chosen.shape[-1] != 2:
            raise ConfigError(f"candidates must be (k, n, 2) and (n, 2) arrays, got shapes {roll.shape} "
                              f"and {chosen.shape}")
        self._next_candidates = t + (0.0 if math.isinf(p.candidates_rate_hz) else 1.0 / p.candidates_rate_hz)
        rr = self._rr
        self._time(t)
        strips = np.concatenate([roll, np.full(roll.shape[:2] + (1,), 0.006, np.float32)], axis=2)
        self._rec.log(CANDIDATES, rr.LineStrips3D(strips, colors=[[150, 150, 150]], radii=0.002))
        self._rec.log(CHOSEN, rr.LineStrips3D([np.column_stack([chosen, np.full(len(chosen), 0.012, np.float32)])],
                                              colors=[[255, 170, 0]], radii=0.008))

    def log_costmaps(self, t: float, global_cm, local) -> None:
        """The local cost map (rolling window) and the scan marks of the global one, at
        ``local_costmap_rate_hz``; the whole global cost map every ``global_costmap_period_s``
        when it changed."""
        self._check_open()
        p = self.params
        if t < self._next_local - 1e-9:
            return
        self._next_local = t + (0.0 if math.isinf(p.local_costmap_rate_hz) else 1.0 / p.local_costmap_rate_hz)
        rr = self._rr
        self._time(t)
        self._rec.log(LOCAL_COSTMAP, self._grid(np.asarray(local.cost, dtype=np.uint8), local.frame,
                                                rr.components.Colormap.RvizCostmap, z=0.004,
                                                opacity=p.costmap_opacity, order=2.0))
        if self._marks is None or self._marks[0] is not global_cm.costmap:
            # the global cost map publishes a new snapshot whenever its obstacle layer changed a cell,
            # so the marks are found again (a pass over the whole map) only then
            marks = (global_cm.obstacles.grid == 254) & (global_cm.static != 254)
            rows, cols = np.nonzero(marks)
            x, y = global_cm.frame.cell_to_world(rows, cols)
            self._marks = (global_cm.costmap, rr.Points3D(
                np.column_stack([np.atleast_1d(x), np.atleast_1d(y), np.full(rows.size, 0.03)]).astype(np.float32),
                radii=0.5 * global_cm.frame.resolution, colors=[[220, 30, 30]]))
        self._rec.log(MARKS, self._marks[1])
        if global_cm.updates and t >= self._next_global - 1e-9 and global_cm.costmap is not self._global_seen:
            self._next_global = t + p.global_costmap_period_s
            self._global_seen = global_cm.costmap
            self._rec.log(COSTMAP, self._grid(np.asarray(global_cm.costmap.cost, dtype=np.uint8), global_cm.frame,
                                              rr.components.Colormap.RvizCostmap, z=0.002,
                                              opacity=p.costmap_opacity, order=1.0))

    def log_event(self, t: float, text: str, *, level: str = "INFO") -> None:
        """A run event (start, replan, collision, arrival) in the ``events`` text log."""
        self._check_open()
        lvl = LEVELS.get(str(level).upper())
        if lvl is None:
            raise ConfigError(f"log level {level!r} is not one of {', '.join(sorted(set(LEVELS.values())))}")
        self._time(t)
        self._rec.log(EVENTS, self._rr.TextLog(str(text), level=lvl))

    # ------------------------------------------------------------ sending
    def _traj_row(self) -> None:
        """A row for the open chunk: its points so far, at the time of the newest one."""
        n = len(self._traj)
        if n < 2 or n == self._traj_row_n:
            return
        self._traj_chunks[self._traj_chunk] = self._traj
        self._traj_rows.append((self._traj_chunk, self._traj_t, n))
        self._traj_row_n = n

    def _send_trajectory(self) -> None:
        rr = self._rr
        for chunk, pts in self._traj_chunks.items():
            rows = [(t, n) for c, t, n in self._traj_rows if c == chunk]
            xy = np.asarray(pts, dtype=np.float32)
            strips = [np.column_stack([xy[:n], np.full(n, 0.008, np.float32)]) for _, n in rows]
            self._rec.send_columns(f"{TRAJECTORY}/{chunk}",
                                   indexes=[rr.TimeColumn(TIMELINE, duration=_micro([t for t, _ in rows]))],
                                   columns=rr.LineStrips3D.columns(strips=strips, colors=[TRAIL_RGB] * len(rows),
                                                                   radii=[0.008] * len(rows)))
        self._traj_rows = []
        self._traj_chunks = {}

    def flush(self) -> None:
        """Send the buffered rows now (called automatically every ``flush_period_s``)."""
        rr = self._rr
        rec = self._rec
        if self._t:
            times = [rr.TimeColumn(TIMELINE, duration=_micro(self._t))]
            pose = np.asarray(self._pose)
            n = len(pose)
            trans = np.column_stack([pose[:, 0], pose[:, 1], np.zeros(n)])
            rec.send_columns(ROBOT, indexes=times,
                             columns=rr.Transform3D.columns(translation=trans, quaternion=_yaw_quat(pose[:, 2])))
            vel = np.asarray(self._vel)
            rec.send_columns(LINEAR_VELOCITY, indexes=times,
                             columns=rr.Scalars.columns(scalars=vel[:, :2].ravel()).partition([2] * n))
            rec.send_columns(ANGULAR_VELOCITY, indexes=times,
                             columns=rr.Scalars.columns(scalars=vel[:, 2:].ravel()).partition([2] * n))
            rec.send_columns(CROSS_TRACK_ERROR, indexes=times, columns=rr.Scalars.columns(scalars=self._cte))
            rec.send_columns(CLEARANCE, indexes=times, columns=rr.Scalars.columns(scalars=self._clear))
            carrot = np.zeros((len(self._carrot), 3), dtype=np.float32)
            if self._carrot:
                carrot[:, :2] = self._carrot
                carrot[:, 2] = 0.02
            rec.send_columns(CARROT, indexes=times,
                             columns=rr.Points3D.columns(positions=carrot).partition(self._carrot_len))
        self._send_scans()
        self._traj_row()
        self._send_trajectory()
        self._clear_buffers()

    def _send_scans(self) -> None:
        if not self._scan_t:
            return
        rr = self._rr
        _, _, ca, sa = self._scan_key
        pose = np.asarray(self._scan_pose)                  # (k, 3)
        r = np.vstack(self._scan_r)                         # (k, n)
        ok = np.isfinite(r)
        r = np.where(ok, r, 0.0)                            # no-return rays are dropped below
        ox, oy, oz = self._offset
        lx = ox + r * ca                                    # sensor-frame points, (k, n)
        ly = oy + r * sa
        c, sn = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
        pts = np.empty((int(ok.sum()), 3), dtype=np.float32)
        pts[:, 0] = (pose[:, 0:1] + c * lx - sn * ly)[ok]
        pts[:, 1] = (pose[:, 1:2] + sn * lx + c * ly)[ok]
        pts[:, 2] = oz
        self._rec.send_columns(SCAN, indexes=[rr.TimeColumn(TIMELINE, duration=_micro(self._scan_t))],
                               columns=rr.Points3D.columns(positions=pts).partition(ok.sum(axis=1).tolist()))
        self._scan_t, self._scan_pose, self._scan_r = [], [], []

    def close(self) -> None:
        """Send what is buffered and finish the file (its footer is written here). Idempotent."""
        if self._closed:
            return
        if not self._static_logged:
            self._rec.send_blueprint(self.blueprint(None))
        self._closed = True
        try:
            self.flush()
            self._rec.flush()
        except RuntimeError as exc:  # a viewer that went away: the file sink is still finished below
            warnings.warn(f"rerun: could not deliver everything to {self.url or self.rrd_path}: "
                          f"{str(exc).splitlines()[0]}", RuntimeWarning, stacklevel=2)
        finally:
            self._rec.disconnect()
