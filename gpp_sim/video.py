"""Offscreen MP4 video of a closed-loop run (MuJoCo ``Renderer`` + H.264 through imageio-ffmpeg).

Frames are rendered at the video rate in *simulated* time (frame k shows the
state at t = k / fps), never per physics step. The global plan and the travelled
trail are drawn as scene-only user geoms a few millimetres above the floor:
``mjGEOM_LINE`` segments by default (a line costs the software rasteriser next to
nothing; capsules, ``line_style='capsule'``, cost several times the whole frame
when there are hundreds), thinned to ``max_plan_segments`` / ``max_trail_segments``
(each line geom costs a few microseconds, Python call and draw: 2 x 200 about 2 ms a frame;
the trail keeps its newest points at full resolution, see :func:`thin_trail`).

Rendering only reads ``MjData`` (``mjv_updateScene``); it never calls ``mj_forward``
or writes the simulation's data, so a run with video follows the same trajectory
bit for bit as one without.

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` when ``mujoco`` is first
imported, so :func:`ensure_gl_backend` must run before that (the CLI calls it
first thing); it sets ``egl`` when unset and falls back to ``osmesa`` when EGL
cannot make a context.

``camera``: ``"tracking"`` (follows the robot), ``"overview"`` (whole map), or
``"both"``: the two views side by side, each ``width`` x ``height``, so a "both"
frame is ``2 * width`` x ``height`` pixels (tracking left, overview right).

``overview_every`` (with ``camera='both'``) renders the overview, which sees every wall
box and costs several times the chase view, only every k-th frame and reuses it in
between (``gpp-sim run`` uses 6: the overview moves at 5 Hz, the chase view at 30).

``overlay`` (on in ``gpp-sim run``'s videos) writes a text box on each frame with
Pillow: simulated time, speed, distance to the goal (``set_goal``), status and the
number of replans (counted from the plans the caller passes), a label per view and a
legend of the plan and trail colours. Only a small corner of the frame is converted,
so it costs a fraction of a millisecond next to the rendering.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .config import check_output_file
from .errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

CAMERAS = ("tracking", "overview", "both")
LINE_STYLES = ("line", "capsule")
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")
GL_BACKENDS = ("egl", "osmesa")

_PROBE = ("import mujoco\n"
          "from mujoco.rendering.classic import gl_context\n"
          "ctx = gl_context.GLContext(16, 16)\n"
          "ctx.make_current()\n"
          "ctx.free()\n")


def _probe_backend(name: str, timeout: float = 60.0) -> bool:
    """Whether MuJoCo can make an offscreen GL context with ``MUJOCO_GL=name`` (checked in a child process)."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


def ensure_gl_backend() -> str:
    """Set ``MUJOCO_GL`` for headless rendering if unset: ``egl``, else ``osmesa``; returns the value.

    Call before ``mujoco`` is imported anywhere in the process (MuJoCo reads the
    variable at import). A value already set by the user is kept as is.
    """
    current = os.environ.get("MUJOCO_GL", "").strip()
    if current:
        return current
    if "mujoco" in sys.modules:
        # too late to choose for this process; the Renderer will say so if it fails
        return ""
    for name in GL_BACKENDS:
        if _probe_backend(name):
            os.environ["MUJOCO_GL"] = name
            return name
    os.environ["MUJOCO_GL"] = GL_BACKENDS[0]
    return GL_BACKENDS[0]


def _rgba(name: str, v) -> tuple[float, float, float, float]:
    t = tuple(float(c) for c in v)
    if len(t) != 4 or not all(0.0 <= c <= 1.0 for c in t):
        raise ConfigError(f"video {name} must be four numbers in [0, 1] (r, g, b, a), got {v!r}")
    return t


@dataclass(frozen=True)
class VideoParams:
    """Video settings. ``crf``: H.264 constant rate factor (0 lossless .. 51 worst; 23 is
    x264's default); ``preset``: x264 speed preset; ``line_width``: pixels for
    ``line_style='line'``, metres (diameter) for ``'capsule'``; ``multisamples``:
    MSAA samples of the offscreen buffer (MuJoCo's default is 4, which doubles the
    frame time of the software rasteriser; 0 keeps the edges hard and the video fast);
    ``simplify_tolerance_m``: plan and trail are simplified (Ramer-Douglas-Peucker) to
    this many metres before the segment caps apply (0: no simplification).
    """

    fps: int = 30
    width: int = 640
    height: int = 480
    camera: str = "tracking"
    shadows: bool = False
    multisamples: int = 0
    codec: str = "libx264"
    crf: int = 23
    preset: str = "veryfast"
    line_style: str = "line"
    line_width: float = 3.0
    line_height: float = 0.01
    simplify_tolerance_m: float = 0.01
    max_plan_segments: int = 200
    max_trail_segments: int = 200
    plan_rgba: tuple[float, float, float, float] = (0.1, 0.45, 1.0, 1.0)
    trail_rgba: tuple[float, float, float, float] = (0.9, 0.15, 0.1, 1.0)
    overlay: bool = False
    overview_every: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or not 1 <= self.fps <= 240:
            raise ConfigError(f"video fps must be an integer in 1..240, got {self.fps!r}")
        for key in ("width", "height"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 16 or v % 2:
                raise ConfigError(f"video {key} must be an even integer >= 16 pixels (H.264 yuv420p), got {v!r}")
        if self.camera not in CAMERAS:
            raise ConfigError(f"unknown video camera {self.camera!r}; choose one of {', '.join(CAMERAS)}")
        if isinstance(self.multisamples, bool) or not isinstance(self.multisamples, int) \
                or not 0 <= self.multisamples <= 16:
            raise ConfigError(f"video multisamples must be an integer in 0..16, got {self.multisamples!r}")
        if self.line_style not in LINE_STYLES:
            raise ConfigError(f"video line_style must be one of {', '.join(LINE_STYLES)}, got {self.line_style!r}")
        if isinstance(self.crf, bool) or not isinstance(self.crf, int) or not 0 <= self.crf <= 51:
            raise ConfigError(f"video crf must be an integer in 0..51, got {self.crf!r}")
        if not (self.line_width > 0 and math.isfinite(self.line_width)):
            raise ConfigError(f"video line_width must be > 0, got {self.line_width!r}")
        if not (self.simplify_tolerance_m >= 0 and math.isfinite(self.simplify_tolerance_m)):
            raise ConfigError(f"video simplify_tolerance_m must be >= 0, got {self.simplify_tolerance_m!r}")
        if not math.isfinite(self.line_height):
            raise ConfigError(f"video line_height must be finite, got {self.line_height!r}")
        for key in ("max_plan_segments", "max_trail_segments"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"video {key} must be an integer >= 0, got {v!r}")
        if isinstance(self.overview_every, bool) or not isinstance(self.overview_every, int) \
                or not 1 <= self.overview_every <= 30:
            raise ConfigError(f"video overview_every must be an integer in 1..30, got {self.overview_every!r}")
        _rgba("plan_rgba", self.plan_rgba)
        _rgba("trail_rgba", self.trail_rgba)

    @property
    def frame_size(self) -> tuple[int, int]:
        """(width, height) of one encoded frame; "both" puts two views side by side."""
        return (2 * self.width if self.camera == "both" else self.width, self.height)


def check_video_path(path: str | os.PathLike) -> Path:
    """The output path, or a ConfigError saying why a video cannot be written there."""
    return check_output_file(path, suffixes=VIDEO_SUFFIXES, what="video file", example="run.mp4")


def _xy(xy, what: str) -> np.ndarray:
    """Finite (x, y) rows of an N x 2+ array."""
    a = np.asarray(xy, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] < 2:
        raise ConfigError(f"{what} must be an N x 2 array of (x, y), got shape {a.shape}")
    a = a[:, :2]
    return a[np.all(np.isfinite(a), axis=1)]


def simplify_polyline(xy: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the fewest of the points (first and last kept) such that every
    dropped point lies within ``tolerance`` of the simplified line. ``tolerance <= 0`` keeps all."""
    a = np.asarray(xy, dtype=np.float64)
    n = len(a)
    if n < 3 or tolerance <= 0:
        return a
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        p0, d = a[i], a[j] - a[i]
        q = a[i + 1:j] - p0
        L2 = float(d @ d)
        if L2 > 0.0:   # distance to the segment p0 -> p0 + d
            u = np.clip((q @ d) / L2, 0.0, 1.0)
            dist = np.hypot(q[:, 0] - u * d[0], q[:, 1] - u * d[1])
        else:
            dist = np.hypot(q[:, 0], q[:, 1])
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return a[keep]


def thin_polyline(xy: np.ndarray | None, max_segments: int) -> np.ndarray:
    """At most ``max_segments + 1`` points of ``xy`` (N x 2+), evenly by index, first and last kept."""
    if xy is None or max_segments <= 0:
        return np.zeros((0, 2))
    a = _xy(xy, "polyline")
    if len(a) <= max_segments + 1:
        return a
    idx = np.unique(np.round(np.linspace(0, len(a) - 1, max_segments + 1)).astype(np.int64))
    return a[idx]


def thin_trail(xy: np.ndarray | None, max_segments: int) -> np.ndarray:
    """Like :func:`thin_polyline`, but the newest half of the budget keeps the trail's last points
    at full resolution (close behind the robot, where the tracking camera looks)."""
    if xy is None or max_segments <= 0:
        return np.zeros((0, 2))
    a = _xy(xy, "trail")
    k = max_segments // 2
    if len(a) <= max_segments + 1 or k == 0:
        return thin_polyline(a, max_segments)
    head = thin_polyline(a[:len(a) - k], max_segments - k)      # ends at a[-k - 1], where the tail starts
    return np.vstack([head, a[len(a) - k:]])


def _rgb(rgba) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in rgba[:3])


class _Hud:
    """The overlay: a text box (time, speed, distance to goal, status, replans), view labels, legend."""

    def __init__(self, model, params: VideoParams):
        from PIL import ImageFont

        from .robot import RobotHandles

        self.params = params
        try:
            self.base = RobotHandles.from_model(model).base_body
        except Exception:  # noqa: BLE001 - a model without the robot: no speed or distance
            self.base = None
        size = max(10, params.height // 32)
        try:
            self.font = ImageFont.load_default(size=size)
        except TypeError:          # Pillow < 10.1: the fixed bitmap font
            self.font = ImageFont.load_default()
        self.line_h = size + 4
        self.goal: tuple[float, float] | None = None
        self.tolerance = 0.0
        self.replans = 0
        self._last: tuple[float, float, float] | None = None    # t, x, y of the previous frame
        self._speed = 0.0

    def lines(self, data) -> list[str]:
        t = float(data.time)
        out = [f"t {t:6.1f} s"]
        if self.base is not None:
            x, y = (float(v) for v in data.xpos[self.base, :2])
            if self._last is not None and t > self._last[0]:
                self._speed = math.hypot(x - self._last[1], y - self._last[2]) / (t - self._last[0])
            self._last = (t, x, y)
            out.append(f"speed {self._speed:4.2f} m/s")
            if self.goal is not None:
                d = math.hypot(self.goal[0] - x, self.goal[1] - y)
                out.append(f"to goal {d:5.2f} m")
                status = "at goal" if d <= self.tolerance else ("driving" if self._speed > 0.01 else "turning / stopped")
                out.append(f"status {status}")
        out.append(f"replans {self.replans}")
        return out

    def draw(self, frame: np.ndarray, data, views) -> None:
        from PIL import Image, ImageDraw

        p = self.params
        lines = self.lines(data)
        box_w = min(p.width, 11 * self.line_h)
        box_h = min(p.height, self.line_h * (len(lines) + 1) + 6)
        region = frame[:box_h, :box_w]
        img = Image.fromarray(np.ascontiguousarray(region))
        d = ImageDraw.Draw(img)
        d.rectangle((0, 0, box_w, box_h), fill=(20, 20, 20))
        for i, text in enumerate(lines):
            d.text((6, 3 + i * self.line_h), text, fill=(255, 255, 255), font=self.font)
        y = 3 + len(lines) * self.line_h + self.line_h // 2
        for k, (label, rgba) in enumerate((("plan", p.plan_rgba), ("trail", p.trail_rgba))):
            x0 = 6 + k * (box_w // 2)
            d.line((x0, y, x0 + 18, y), fill=_rgb(rgba), width=3)
            d.text((x0 + 22, y - self.line_h // 2), label, fill=(255, 255, 255), font=self.font)
        region[...] = np.asarray(img)
        for j, name in enumerate(views):      # view labels, bottom left of each view
            label = "chase" if name == "tracking" else name
            lw, lh = 8 * len(label) + 12, self.line_h + 4
            y0, x0 = p.height - lh, j * p.width
            patch = frame[y0:, x0:x0 + lw]
            img = Image.fromarray(np.ascontiguousarray(patch))
            d = ImageDraw.Draw(img)
            d.rectangle((0, 0, lw, lh), fill=(20, 20, 20))
            d.text((6, 2), label, fill=(255, 255, 255), font=self.font)
            patch[...] = np.asarray(img)


class VideoRecorder:
    """Renders frames of a run at ``params.fps`` of simulated time into an H.264 file.

    Call ``due(data.time)`` at the control (or physics) rate and ``capture(data, ...)``
    when it is true; a call that skipped frame times (the caller ticks slower than
    ``fps``) writes the current image for each of them, so the video always runs at
    simulated speed. ``close(final_data=data)`` adds the frames up to the run's end:
    a run of T seconds then has ``ceil(T * fps)`` frames.

    The model's ``vis.global_.offwidth`` / ``offheight`` are raised to the requested
    size when smaller (a visual setting, no effect on physics); ConfigError for a
    camera the model lacks, an unwritable path, or no usable OpenGL backend.
    """

    def __init__(self, model: "mujoco.MjModel", path: str | os.PathLike, *, params: VideoParams = VideoParams()):
        ensure_gl_backend()
        import mujoco

        self._mj = mujoco
        self.params = params
        self.path = check_video_path(path)
        self.model = model
        views = ("tracking", "overview") if params.camera == "both" else (params.camera,)
        self._cam_ids = []
        for name in views:
            cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if cid < 0:
                have = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
                raise ConfigError(f"video camera {name!r} is not in the model (it has: "
                                  f"{', '.join(n or '?' for n in have) or 'no cameras'})")
            self._cam_ids.append(cid)
        # offscreen buffer: raise it to the requested size (visual settings only, not physics)
        g = model.vis.global_
        self.buffer_raised = params.width > g.offwidth or params.height > g.offheight
        g.offwidth = max(int(g.offwidth), params.width)
        g.offheight = max(int(g.offheight), params.height)
        budget = params.max_plan_segments + params.max_trail_segments
        max_geom = int(model.ngeom + model.nsite + model.ncam + model.nlight + 2 * model.nbody + 200 + budget)
        samples = int(model.vis.quality.offsamples)
        model.vis.quality.offsamples = params.multisamples
        try:
            self._renderer = mujoco.Renderer(model, height=params.height, width=params.width, max_geom=max_geom)
        except Exception as exc:  # the GL layer raises assorted types (ImportError, RuntimeError, GLError)
            gl = os.environ.get("MUJOCO_GL", "") or "unset"
            raise ConfigError(f"offscreen rendering is unavailable (MUJOCO_GL={gl}: {str(exc).splitlines()[0]}); "
                              "set MUJOCO_GL=egl (or osmesa) before Python starts, or call "
                              "gpp_sim.video.ensure_gl_backend() before importing mujoco") from None
        finally:
            model.vis.quality.offsamples = samples  # read once, when the GL context was made
        self._scene = self._renderer.scene
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(params.shadows)
        self._geom_type = mujoco.mjtGeom.mjGEOM_LINE if params.line_style == "line" else mujoco.mjtGeom.mjGEOM_CAPSULE
        self._eye = np.eye(3).ravel()
        self._zero = np.zeros(3)
        self._plan_rgba = np.asarray(params.plan_rgba, dtype=np.float32)
        self._trail_rgba = np.asarray(params.trail_rgba, dtype=np.float32)
        self._plan_src: np.ndarray | None = None
        self._plan_pts = np.zeros((0, 3))
        self._trail_done = np.zeros((0, 2))   # simplified trail up to raw point self._trail_j
        self._trail_j = 0
        self._frame = np.empty((params.height, params.frame_size[0], 3), dtype=np.uint8)
        self._views = views
        self._renders = 0
        self._hud = _Hud(model, params) if params.overlay else None
        self._writer = None
        self._next = 0               # index of the next frame to write
        self.frames = 0
        self._closed = False

    def set_goal(self, goal, tolerance: float) -> None:
        """The goal (x, y[, yaw]) and its xy tolerance, for the overlay's distance and status."""
        if self._hud is not None:
            self._hud.goal = (float(goal[0]), float(goal[1]))
            self._hud.tolerance = float(tolerance)

    # ------------------------------------------------------------ timing
    def _last_frame(self, t: float, *, inclusive: bool = True) -> int:
        """Index of the last frame with time <= t (inclusive) or < t, to 1e-6 of a frame period."""
        x = float(t) * self.params.fps
        return math.floor(x + 1e-6) if inclusive else math.ceil(x - 1e-6) - 1

    def due(self, t: float) -> bool:
        """Whether a frame is due at simulated time ``t`` (frames at t = k / fps)."""
        return not self._closed and self._last_frame(t) >= self._next

    # ------------------------------------------------------------ drawing
    def _lift(self, pts: np.ndarray) -> np.ndarray:
        out = np.empty((len(pts), 3))
        out[:, :2] = pts
        out[:, 2] = self.params.line_height
        return out

    def _trail_points(self, xy) -> np.ndarray:
        """The trail simplified incrementally: the caller's trail only grows, so points up to the
        last simplified one are kept from the previous frame and only the new ones are processed."""
        if xy is None:
            return np.zeros((0, 3))
        a = _xy(xy, "trail")
        n = len(a)
        j = self._trail_j
        done = self._trail_done
        if n == 0 or len(done) == 0 or n <= j or not (np.array_equal(a[0], done[0]) and np.array_equal(a[j], done[-1])):
            done, j = a[:1], 0          # a new trail (or a different one): start over
        if n - 1 - j >= 64:
            done = np.vstack([done, simplify_polyline(a[j:], self.params.simplify_tolerance_m)[1:]])
            j = n - 1
        self._trail_done, self._trail_j = done, j
        pts = np.vstack([done, a[j + 1:]]) if n > j + 1 else done
        return self._lift(thin_trail(pts, self.params.max_trail_segments))

    def _add_polyline(self, pts: np.ndarray, rgba: np.ndarray) -> None:
        mj = self._mj
        sc = self._scene
        n = min(len(pts) - 1, sc.maxgeom - sc.ngeom)
        if n <= 0:
            return
        kind, width = self._geom_type, self.params.line_width
        if kind == mj.mjtGeom.mjGEOM_CAPSULE:
            width = 0.5 * width  # connector width of a capsule is its radius
        base = sc.ngeom
        geoms = sc.geoms
        for i in range(n):
            g = geoms[base + i]
            mj.mjv_initGeom(g, kind, self._zero, self._zero, self._eye, rgba)
            mj.mjv_connector(g, kind, width, pts[i], pts[i + 1])
        sc.ngeom = base + n

    def _render_views(self, data, plan_pts: np.ndarray, trail_pts: np.ndarray) -> np.ndarray:
        w = self.params.width
        self._renders += 1
        for j, cid in enumerate(self._cam_ids):
            if (len(self._cam_ids) > 1 and self._views[j] == "overview" and self._renders > 1
                    and (self._renders - 1) % self.params.overview_every):
                continue        # the whole-map view costs most (every wall in sight): kept from its last render
            self._renderer.update_scene(data, camera=cid)
            self._add_polyline(plan_pts, self._plan_rgba)
            self._add_polyline(trail_pts, self._trail_rgba)
            self._renderer.render(out=self._frame[:, j * w:(j + 1) * w])
        return self._frame

    def render(self, data, *, plan_xy: np.ndarray | None = None, trail_xy: np.ndarray | None = None) -> np.ndarray:
        """The frame for ``data`` as an (H, W, 3) uint8 array (a view reused by the next call)."""
        if plan_xy is None:
            plan_pts = np.zeros((0, 3))
        else:
            src = np.asarray(plan_xy)
            if self._plan_src is None or self._plan_src.shape != src.shape or not np.array_equal(self._plan_src, src):
                if self._hud is not None and self._plan_src is not None:
                    self._hud.replans += 1
                self._plan_src = src.copy()
                simple = simplify_polyline(_xy(src, "plan"), self.params.simplify_tolerance_m)
                self._plan_pts = self._lift(thin_polyline(simple, self.params.max_plan_segments))
            plan_pts = self._plan_pts
        trail_pts = self._trail_points(trail_xy)
        frame = self._render_views(data, plan_pts, trail_pts)
        if self._hud is not None:
            self._hud.draw(frame, data, self._views)
        return frame

    # ------------------------------------------------------------ output
    def _open_writer(self):
        import imageio_ffmpeg

        p = self.params
        w, h = p.frame_size
        try:
            gen = imageio_ffmpeg.write_frames(
                str(self.path), (w, h), pix_fmt_in="rgb24", pix_fmt_out="yuv420p", fps=p.fps, codec=p.codec,
                quality=None, macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-crf", str(p.crf), "-preset", p.preset]
                + (["-movflags", "+faststart"] if self.path.suffix.lower() in (".mp4", ".mov") else []))
            gen.send(None)  # start ffmpeg
        except (OSError, RuntimeError) as exc:
            raise ConfigError(f"{self.path}: cannot start the video encoder ({exc})") from None
        return gen

    def _write(self, frame: np.ndarray, count: int) -> None:
        if self._writer is None:
            self._writer = self._open_writer()
        try:
            for _ in range(count):
                self._writer.send(frame)
        except (OSError, RuntimeError) as exc:
            raise ConfigError(f"{self.path}: writing the video failed ({exc})") from None
        self.frames += count

    def _due_count(self, t: float, *, inclusive: bool) -> int:
        """Number of frames not yet written whose time is <= t (inclusive) or < t."""
        return max(0, self._last_frame(t, inclusive=inclusive) + 1 - self._next)

    def capture(self, data, *, plan_xy: np.ndarray | None = None, trail_xy: np.ndarray | None = None) -> int:
        """Render ``data`` (plan and trail drawn in the scene) for every frame due by ``data.time``.

        Returns the number of frames written (0 when none is due).
        """
        if self._closed:
            raise RuntimeError("VideoRecorder is closed")
        n = self._due_count(data.time, inclusive=True)
        if n == 0:
            return 0
        frame = self.render(data, plan_xy=plan_xy, trail_xy=trail_xy)
        self._write(frame, n)
        self._next += n
        return n

    def close(self, *, final_data=None, plan_xy: np.ndarray | None = None, trail_xy: np.ndarray | None = None) -> int:
        """Finish the file; returns the number of frames written. Idempotent.

        With ``final_data`` (the run's last state), frames due before its time that
        the loop did not reach are rendered from it first.
        """
        if self._closed:
            return self.frames
        try:
            if final_data is not None:
                n = self._due_count(final_data.time, inclusive=False)
                if n:
                    self._write(self.render(final_data, plan_xy=plan_xy, trail_xy=trail_xy), n)
                    self._next += n
            if self._writer is None and self.frames == 0:
                pass  # nothing rendered: no file
            elif self._writer is not None:
                try:
                    self._writer.close()
                except (OSError, RuntimeError) as exc:
                    raise ConfigError(f"{self.path}: finishing the video failed ({exc})") from None
        finally:
            self._writer = None
            self._renderer.close()
            self._closed = True
        return self.frames

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
