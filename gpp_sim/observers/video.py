"""Offscreen MP4 video of a closed-loop run (MuJoCo ``Renderer`` + H.264 through imageio-ffmpeg).

Frames are rendered at the video rate in *simulated* time (frame k shows the
state at t = k / fps), never per physics step.

Cost (the CPU rasteriser, llvmpipe, is most of it): the overview sees every wall, so its
static scene (floor, walls, obstacles: MuJoCo's static category) is rendered ONCE, and each
frame copies that image and draws the moving parts on it in numpy (plan, trail, people, the
robot as a disc with a heading tick), projected with the overview camera's pinhole
(:class:`Projection`) and painted by small numba rasterisers. The chase view follows the robot,
so MuJoCo renders it, every ``chase_every`` frames at ``1 / chase_scale`` of its size (scaled
up by pixel repetition), with the plan and trail as scene-only ``mjGEOM_LINE`` user geoms a few
millimetres above the floor, thinned to ``max_plan_segments`` / ``max_trail_segments`` (the trail
keeps its newest points at full resolution, see :func:`thin_trail`). Both renderers draw the
floor plane with a rendering grid of ``floor_grid_m`` (the worlds' 5 cm grid is most of a
frame's cost and changes no pixel). H.264 encoding runs in a thread behind a bounded queue;
its failures are raised by ``close``.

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

``overlay`` (on in ``gpp-sim run``'s videos) writes a text box on each frame with
Pillow: simulated time, speed, distance to the goal (``set_goal``), status and the
number of replans (counted from the plans the caller passes), a label per view and a
legend (plan, trail, robot, person, obstacle). Only a small corner of the frame is
converted, so it costs a fraction of a millisecond.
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

from ..config import check_output_file
from ..errors import ConfigError
from ..kernels import njit
from ..world.scene import OBSTACLE_RGBA, PERSON_RGBA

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


def _int_in(name: str, v, lo: int, hi: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ConfigError(f"video {name} must be an integer in {lo}..{hi}, got {v!r}")


def _rgba(name: str, v) -> tuple[float, float, float, float]:
    t = tuple(float(c) for c in v)
    if len(t) != 4 or not all(0.0 <= c <= 1.0 for c in t):
        raise ConfigError(f"video {name} must be four numbers in [0, 1] (r, g, b, a), got {v!r}")
    return t


@dataclass(frozen=True)
class VideoParams:
    """Video settings. ``crf``: H.264 constant rate factor (0 lossless .. 51 worst; 23 is
    x264's default); ``preset``: x264 speed preset; ``line_width``: pixels for
    ``line_style='line'`` (and the overview's overlays), metres (diameter) for ``'capsule'``;
    ``multisamples``: MSAA samples of the offscreen buffer (MuJoCo's default is 4, which doubles
    the frame time of the software rasteriser; 0 keeps the edges hard and the video fast);
    ``simplify_tolerance_m``: plan and trail are simplified (Ramer-Douglas-Peucker) to
    this many metres before the segment caps apply (0: no simplification).
    ``chase_every``: the chase view is rendered every k-th frame and repeated in between;
    ``chase_scale``: it is rendered at ``width / k`` x ``height / k`` and scaled up k times;
    ``floor_grid_m``: the rendering grid of plane geoms (0: the model's own);
    ``queue_frames``: frames the encoder thread may fall behind before the loop waits;
    ``encoder_threads``: ffmpeg's encoder threads (0: its own choice, one per core and more; one
    costs about a fifth less CPU per frame, and the loop needs the other core anyway).
    ``robot_rgba`` / ``person_rgba`` / ``obstacle_rgba``: the overview's markers and the legend
    (people and obstacles default to the world's materials, so both views agree);
    ``robot_marker_px`` / ``person_marker_px``: the least radius of those markers in pixels.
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
    robot_rgba: tuple[float, float, float, float] = (1.0, 0.85, 0.1, 1.0)
    person_rgba: tuple[float, float, float, float] = PERSON_RGBA
    obstacle_rgba: tuple[float, float, float, float] = OBSTACLE_RGBA
    robot_radius_m: float = 0.105
    robot_marker_px: float = 5.0
    person_marker_px: float = 3.0
    overlay: bool = False
    chase_every: int = 1
    chase_scale: int = 1
    floor_grid_m: float = 1.0
    queue_frames: int = 16
    encoder_threads: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or not 1 <= self.fps <= 240:
            raise ConfigError(f"video fps must be an integer in 1..240, got {self.fps!r}")
        for key in ("width", "height"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 16 or v % 2:
                raise ConfigError(f"video {key} must be an even integer >= 16 pixels (H.264 yuv420p), got {v!r}")
        if self.camera not in CAMERAS:
            raise ConfigError(f"unknown video camera {self.camera!r}; choose one of {', '.join(CAMERAS)}")
        _int_in("multisamples", self.multisamples, 0, 16)
        if self.line_style not in LINE_STYLES:
            raise ConfigError(f"video line_style must be one of {', '.join(LINE_STYLES)}, got {self.line_style!r}")
        _int_in("crf", self.crf, 0, 51)
        for key in ("line_width", "robot_radius_m", "robot_marker_px", "person_marker_px"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise ConfigError(f"video {key} must be a number > 0, got {v!r}")
        for key in ("simplify_tolerance_m", "floor_grid_m"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and v >= 0 and math.isfinite(v)):
                raise ConfigError(f"video {key} must be a number >= 0, got {v!r}")
        if not math.isfinite(self.line_height):
            raise ConfigError(f"video line_height must be finite, got {self.line_height!r}")
        for key in ("max_plan_segments", "max_trail_segments"):
            _int_in(key, getattr(self, key), 0, 1_000_000)
        _int_in("chase_every", self.chase_every, 1, 240)
        _int_in("chase_scale", self.chase_scale, 1, 8)
        _int_in("queue_frames", self.queue_frames, 1, 1024)
        _int_in("encoder_threads", self.encoder_threads, 0, 64)
        if self.width % self.chase_scale or self.height % self.chase_scale:
            raise ConfigError(f"video chase_scale {self.chase_scale} must divide width {self.width} "
                              f"and height {self.height}")
        for key in ("plan_rgba", "trail_rgba", "robot_rgba", "person_rgba", "obstacle_rgba"):
            _rgba(key, getattr(self, key))

    @classmethod
    def from_mapping(cls, values, *, source: str = "video") -> "VideoParams":
        """Settings from a mapping of these field names (others ignored); ConfigError naming ``source``."""
        from ..param_reader import read_dataclass

        return read_dataclass(cls, values, source=source)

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


# ------------------------------------------------------------------ 2-D overlays on a fixed camera's image
class Projection:
    """Pinhole projection of a fixed MuJoCo camera: world points to pixel coordinates of its image.

    ``(col, row)`` are continuous: pixel ``(i, j)`` covers ``[i, i + 1) x [j, j + 1)``, row 0 at the
    top, as ``Renderer.render`` returns the image. The camera looks along its -z axis and ``fovy``
    is the vertical field of view (MuJoCo's convention).
    """

    def __init__(self, pos, xmat, fovy_deg: float, width: int, height: int):
        self.pos = np.asarray(pos, dtype=np.float64).copy()
        self.rot = np.asarray(xmat, dtype=np.float64).reshape(3, 3).copy()
        self.focal = 0.5 * height / math.tan(math.radians(float(fovy_deg)) / 2.0)
        self.width, self.height = int(width), int(height)

    @classmethod
    def of_camera(cls, model, data, camera_id: int, width: int, height: int) -> "Projection":
        return cls(data.cam_xpos[camera_id], data.cam_xmat[camera_id], float(model.cam_fovy[camera_id]), width, height)

    def __call__(self, xyz) -> np.ndarray:
        """N x 2 (col, row) of N x 3 world points (N x 2: on the floor, z = 0); NaN behind the camera."""
        p = np.asarray(xyz, dtype=np.float64)
        if p.ndim == 1:
            p = p[None, :]
        if p.shape[1] == 2:
            p = np.column_stack([p, np.zeros(len(p))])
        c = (p - self.pos) @ self.rot          # camera-frame coordinates (rot's columns are its axes)
        depth = -c[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            col = 0.5 * self.width + self.focal * c[:, 0] / depth
            row = 0.5 * self.height - self.focal * c[:, 1] / depth
        out = np.column_stack([col, row])
        out[depth <= 0] = np.nan
        return out

    def pixels_per_metre(self, xyz) -> float:
        """Image scale at a floor point (metres on the floor to pixels)."""
        p = np.asarray(xyz, dtype=np.float64)[:3]
        a = self(np.array([[p[0], p[1], 0.0], [p[0] + 1.0, p[1], 0.0]]))
        return float(np.hypot(*(a[1] - a[0])))


@njit(cache=True)
def _paint_polyline(img, pts, half_width, r, g, b):
    """Colour every pixel whose centre lies within ``half_width`` of a segment of ``pts`` (N x 2 col, row)."""
    h, w = img.shape[0], img.shape[1]
    hw2 = half_width * half_width
    for k in range(pts.shape[0] - 1):
        x0, y0, x1, y1 = pts[k, 0], pts[k, 1], pts[k + 1, 0], pts[k + 1, 1]
        if not (np.isfinite(x0) and np.isfinite(y0) and np.isfinite(x1) and np.isfinite(y1)):
            continue
        c0 = max(0, int(np.floor(min(x0, x1) - half_width)))
        c1 = min(w - 1, int(np.ceil(max(x0, x1) + half_width)))
        r0 = max(0, int(np.floor(min(y0, y1) - half_width)))
        r1 = min(h - 1, int(np.ceil(max(y0, y1) + half_width)))
        dx, dy = x1 - x0, y1 - y0
        L2 = dx * dx + dy * dy
        for i in range(r0, r1 + 1):
            py = i + 0.5
            for j in range(c0, c1 + 1):
                px = j + 0.5
                u = 0.0
                if L2 > 0.0:
                    u = ((px - x0) * dx + (py - y0) * dy) / L2
                    u = min(1.0, max(0.0, u))
                ex, ey = px - x0 - u * dx, py - y0 - u * dy
                if ex * ex + ey * ey <= hw2:
                    img[i, j, 0] = r
                    img[i, j, 1] = g
                    img[i, j, 2] = b


@njit(cache=True)
def _paint_discs(img, centres, radii, r, g, b):
    """Colour every pixel whose centre lies within ``radii[k]`` of ``centres[k]`` (col, row)."""
    h, w = img.shape[0], img.shape[1]
    for k in range(centres.shape[0]):
        cx, cy, rad = centres[k, 0], centres[k, 1], radii[k]
        if not (np.isfinite(cx) and np.isfinite(cy)):
            continue
        for i in range(max(0, int(np.floor(cy - rad))), min(h - 1, int(np.ceil(cy + rad))) + 1):
            for j in range(max(0, int(np.floor(cx - rad))), min(w - 1, int(np.ceil(cx + rad))) + 1):
                ex, ey = j + 0.5 - cx, i + 0.5 - cy
                if ex * ex + ey * ey <= rad * rad:
                    img[i, j, 0] = r
                    img[i, j, 1] = g
                    img[i, j, 2] = b


def draw_polyline(img: np.ndarray, pts: np.ndarray, width: float, rgb) -> None:
    """Draw ``pts`` (N x 2 pixel col, row) ``width`` pixels wide into ``img`` (H x W x 3 uint8), in place."""
    if len(pts) >= 2:
        _paint_polyline(img, np.ascontiguousarray(pts, dtype=np.float64), 0.5 * float(width), *map(int, rgb))


def draw_discs(img: np.ndarray, centres: np.ndarray, radii, rgb) -> None:
    """Draw filled discs (centres N x 2 pixel col, row; radii in pixels) into ``img``, in place."""
    if len(centres):
        radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(centres),)).copy()
        _paint_discs(img, np.ascontiguousarray(centres, dtype=np.float64), radii, *map(int, rgb))


OUTLINE_RGB = (20, 20, 20)
GLYPH_PAD = 3      # pixels each side of a HUD glyph's advance (overhangs of italic or wide glyphs)


class _FrustumCull:
    """Takes the static geoms (walls, obstacles) that a perspective camera cannot see out of its
    scene before rendering: the chase view sees a few walls of hundreds, and the software rasteriser
    pays about 10 us for each geom drawn. A geom whose bounding sphere (``modelrbound``, MuJoCo's
    ``geom_rbound`` about its centre) lies wholly outside one plane of the view frustum reaches no
    pixel, so the image is unchanged; culled geoms get type ``mjGEOM_NONE``, which ``mjr_render``
    draws as nothing (``mjv_updateScene`` writes every geom anew each frame). Off with shadows or
    reflective materials, through which unseen geoms show."""

    MARGIN = 1.05     # frustum half-extents widened by 5 %, bounding radii by 1 cm: conservative

    def __init__(self, model, params: VideoParams):
        import mujoco

        self._mj = mujoco
        self.enabled = not params.shadows and not bool(np.any(model.mat_reflectance > 0))
        self._slots = np.zeros(0, dtype=np.int64)
        self._objid: tuple[int, ...] = ()
        self._centre = np.zeros((0, 3))
        self._radius = np.zeros(0)
        self.culled = 0

    def _find(self, scene) -> None:
        """Slots of the scene's static model geoms with a finite bounding sphere, and their spheres."""
        mj = self._mj
        slots, centre, radius, objid = [], [], [], []
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if (g.category == mj.mjtCatBit.mjCAT_STATIC and g.objtype == mj.mjtObj.mjOBJ_GEOM
                    and g.type != mj.mjtGeom.mjGEOM_PLANE and g.modelrbound > 0):
                slots.append(i)
                centre.append(np.array(g.pos, dtype=np.float64))
                radius.append(float(g.modelrbound))
                objid.append(int(g.objid))
        self._slots = np.asarray(slots, dtype=np.int64)
        self._centre = np.asarray(centre, dtype=np.float64).reshape(-1, 3)
        self._radius = np.asarray(radius, dtype=np.float64)
        self._objid = tuple(objid)

    def _current(self, scene) -> bool:
        """Whether the cached slots still hold the same geoms (checked at both ends)."""
        s = self._slots
        if not len(s):
            return False
        geoms = scene.geoms
        return (int(s[-1]) < scene.ngeom and geoms[int(s[0])].objid == self._objid[0]
                and geoms[int(s[-1])].objid == self._objid[-1])

    def outside(self, scene, aspect: float) -> np.ndarray:
        """Scene slots of the static geoms wholly outside the view frustum of ``scene.camera[0]``."""
        cam = scene.camera[0]
        if not self.enabled or cam.orthographic:
            return np.zeros(0, dtype=np.int64)
        if not self._current(scene):
            self._find(scene)
        if not len(self._slots):
            return self._slots
        fwd = np.array(cam.forward, dtype=np.float64)
        up = np.array(cam.up, dtype=np.float64)
        right = np.cross(fwd, up)
        near = float(cam.frustum_near)
        top, bottom = self.MARGIN * float(cam.frustum_top), self.MARGIN * float(cam.frustum_bottom)
        half = self.MARGIN * max(float(cam.frustum_width), 0.5 * aspect * (float(cam.frustum_top) - float(cam.frustum_bottom)))
        c = float(cam.frustum_center)
        d = self._centre - np.array(cam.pos, dtype=np.float64)
        x, y, z = d @ right, d @ up, d @ fwd          # camera frame: right, up, depth
        r = self._radius + 0.01
        out = near - z > r                             # behind the near plane
        for nx, ny, nz in ((near, 0.0, -(c + half)), (-near, 0.0, c - half), (0.0, near, -top), (0.0, -near, bottom)):
            out |= (nx * x + ny * y + nz * z) / math.sqrt(nx * nx + ny * ny + nz * nz) > r
        return self._slots[out]

    def apply(self, scene, aspect: float) -> int:
        """Cull the static geoms outside the frustum; the number culled."""
        none = self._mj.mjtGeom.mjGEOM_NONE
        geoms = scene.geoms
        idx = self.outside(scene, aspect)
        for i in idx.tolist():
            geoms[i].type = none
        self.culled = len(idx)
        return self.culled


class _MovingParts:
    """What moves in a run, drawn over a static image of the scene: plan, trail, people (actors)
    and the robot (a disc with a heading tick, at least ``robot_marker_px`` across its radius so
    it stays visible on a whole-map view).

    The plan and the trail are kept drawn on a copy of the static image (``layer``): a new plan
    redraws it (background, plan, then the whole trail over it); between plans only the trail's new
    segments are added, since a trail only grows. The trail is drawn from its points as given (every
    point: the overview's lines are painted in numpy, not MuJoCo geoms with a budget)."""

    def __init__(self, model, params: VideoParams, projection: Projection, background: np.ndarray):
        import mujoco

        from ..world.obstacles import ACTOR_PREFIX
        from ..world.robot import RobotHandles

        self.params = params
        self.proj = projection
        self.background = background
        self.layer = background.copy()
        self._plan: np.ndarray | None = None      # the plan drawn on the layer (by identity)
        self._trail = np.zeros((0, 2))           # the trail points drawn on the layer
        try:
            self.base = RobotHandles.from_model(model).base_body
        except Exception:  # noqa: BLE001 - a model without the robot: nothing to mark
            self.base = None
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(model.ngeom)]
        self.people = np.array([i for i, n in enumerate(names) if n.startswith(ACTOR_PREFIX)], dtype=np.int64)
        self.people_r = model.geom_size[self.people, 0].copy() if len(self.people) else np.zeros(0)

    def _continues(self, trail: np.ndarray) -> bool:
        """Whether ``trail`` is the drawn trail with points added at its end."""
        n = len(self._trail)
        return n == 0 or (len(trail) >= n and np.array_equal(trail[0], self._trail[0])
                          and np.array_equal(trail[n - 1], self._trail[-1]))

    def _update_layer(self, plan_pts: np.ndarray, trail: np.ndarray) -> None:
        p = self.params
        rgb = _rgb(p.trail_rgba)
        if plan_pts is not self._plan or not self._continues(trail):
            self.layer[...] = self.background
            draw_polyline(self.layer, self.proj(plan_pts), p.line_width, _rgb(p.plan_rgba))
            draw_polyline(self.layer, self.proj(trail), p.line_width, rgb)
        elif len(trail) > len(self._trail):
            draw_polyline(self.layer, self.proj(trail[max(0, len(self._trail) - 1):]), p.line_width, rgb)
        self._plan, self._trail = plan_pts, trail

    def draw(self, img: np.ndarray, data, plan_pts: np.ndarray, trail: np.ndarray) -> None:
        """The overview into ``img``: the layer (plan ``plan_pts``, N x 3, and ``trail``, N x 2), then
        the people and the robot as in ``data``."""
        p = self.params
        proj = self.proj
        self._update_layer(plan_pts, trail)
        img[...] = self.layer
        if len(self.people):
            xyz = np.column_stack([data.geom_xpos[self.people, :2], np.zeros(len(self.people))])
            c = proj(xyz)
            ppm = proj.pixels_per_metre(xyz[0])
            rad = np.maximum(self.people_r * ppm, p.person_marker_px)
            draw_discs(img, c, rad + 1.0, OUTLINE_RGB)
            draw_discs(img, c, rad, _rgb(p.person_rgba))
        if self.base is not None:
            x, y = (float(v) for v in data.xpos[self.base, :2])
            m = data.xmat[self.base]
            yaw = math.atan2(float(m[3]), float(m[0]))
            c = proj(np.array([[x, y, 0.0]]))
            rad = max(p.robot_radius_m * proj.pixels_per_metre((x, y, 0.0)), p.robot_marker_px)
            draw_discs(img, c, rad + 1.0, OUTLINE_RGB)
            draw_discs(img, c, rad, _rgb(p.robot_rgba))
            ahead = proj(np.array([[x + math.cos(yaw), y + math.sin(yaw), 0.0]]))[0] - c[0]
            tip = c[0] + (rad + 3.0) * ahead / max(float(np.hypot(*ahead)), 1e-9)
            draw_polyline(img, np.vstack([c[0], tip]), 2.0, OUTLINE_RGB)


@njit(cache=True)
def _set_glyphs(out, atlas, place):
    """Glyph k (atlas columns ``place[k, 0]`` on, ``place[k, 1]`` wide) into ``out`` from column ``place[k, 2]``;
    glyphs are light on a dark box, so where their margins overlap the brighter value is kept."""
    h, w = out.shape[0], out.shape[1]
    rows = min(h, atlas.shape[0])
    for k in range(place.shape[0]):
        a0, n, c0 = place[k, 0], place[k, 1], place[k, 2]
        for j in range(max(0, -c0), min(n, w - c0)):
            for i in range(rows):
                for c in range(3):
                    v = atlas[i, a0 + j, c]
                    if v > out[i, c0 + j, c]:
                        out[i, c0 + j, c] = v


class _Hud:
    """The overlay: a text box (time, speed, distance to goal, status, replans), view labels, legend."""

    def __init__(self, model, params: VideoParams):
        from PIL import ImageFont

        from ..world.robot import RobotHandles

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
        self._boxes: dict[int, np.ndarray] = {}
        self._texts: dict[tuple[str, int, int], np.ndarray] = {}
        self._glyphs: dict[str, tuple[int, int, float]] = {}
        self._atlas = np.zeros((self.line_h, 0, 3), dtype=np.uint8)
        self._blank: dict[tuple[int, int], np.ndarray] = {}

    def legend(self) -> list[tuple[str, tuple[int, int, int], str]]:
        """(label, colour, mark) of each legend entry: ``line`` or ``disc``."""
        p = self.params
        return [("plan", _rgb(p.plan_rgba), "line"), ("trail", _rgb(p.trail_rgba), "line"),
                ("robot", _rgb(p.robot_rgba), "disc"), ("person", _rgb(p.person_rgba), "disc"),
                ("obstacle", _rgb(p.obstacle_rgba), "disc")]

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

    def _box(self, n_lines: int) -> np.ndarray:
        """The text box with its legend drawn and the text rows blank (drawn once per line count)."""
        from PIL import Image, ImageDraw

        p = self.params
        entries = self.legend()
        rows = (len(entries) + 1) // 2
        box_w = min(p.width, 11 * self.line_h)
        box_h = min(p.height, self.line_h * (n_lines + rows) + 8)
        img = Image.new("RGB", (box_w, box_h), OUTLINE_RGB)
        d = ImageDraw.Draw(img)
        for k, (label, rgb, mark) in enumerate(entries):
            y = 3 + (n_lines + k // 2) * self.line_h + self.line_h // 2
            x0 = 6 + (k % 2) * (box_w // 2)
            if mark == "line":
                d.line((x0, y, x0 + 18, y), fill=rgb, width=3)
            else:
                d.ellipse((x0 + 4, y - 5, x0 + 14, y + 5), fill=rgb)
            d.text((x0 + 22, y - self.line_h // 2), label, fill=(255, 255, 255), font=self.font)
        return np.asarray(img)

    def _glyph(self, ch: str) -> tuple[int, int, float]:
        """(first column in the atlas, width, advance in pixels) of one character: drawn once, in white on
        the box colour, ``line_h`` rows with ``GLYPH_PAD`` pixels of margin each side for overhangs."""
        got = self._glyphs.get(ch)
        if got is None:
            from PIL import Image, ImageDraw

            advance = float(self.font.getlength(ch))
            img = Image.new("RGB", (int(math.ceil(advance)) + 2 * GLYPH_PAD, self.line_h), OUTLINE_RGB)
            ImageDraw.Draw(img).text((GLYPH_PAD, 0), ch, fill=(255, 255, 255), font=self.font)
            start = self._atlas.shape[1]
            self._atlas = np.ascontiguousarray(np.concatenate([self._atlas, np.asarray(img)], axis=1))
            got = self._glyphs[ch] = (start, img.width, advance)
        return got

    def _text(self, text: str, width: int, height: int) -> np.ndarray:
        """``text`` in white on the box colour, ``width`` x ``height`` pixels, from 6 pixels in, set from
        glyphs drawn once each (a line of the box changes nearly every frame, and Pillow's text drawing
        was most of the overlay's cost); the same pixels as Pillow's where advances are whole pixels,
        as the default font's are. Lines seen before are kept."""
        key = (text, width, height)
        out = self._texts.get(key)
        if out is None:
            place, x = [], 6.0
            for ch in text:
                start, n, advance = self._glyph(ch)
                place.append((start, n, round(x) - GLYPH_PAD))
                x += advance
            blank = self._blank.get((width, height))
            if blank is None:
                blank = self._blank[(width, height)] = np.full((height, width, 3), OUTLINE_RGB, dtype=np.uint8)
            out = blank.copy()
            if place:
                _set_glyphs(out, self._atlas, np.array(place, dtype=np.int64))
            if len(self._texts) >= 512:
                self._texts.clear()
            self._texts[key] = out
        return out

    def draw(self, frame: np.ndarray, data, views) -> None:
        p = self.params
        lines = self.lines(data)
        box = self._boxes.get(len(lines))
        if box is None:
            box = self._boxes[len(lines)] = self._box(len(lines))
        bh, bw = box.shape[:2]
        region = frame[:bh, :bw]
        region[...] = box
        for i, text in enumerate(lines):
            y0 = 3 + i * self.line_h
            rows = min(self.line_h, bh - y0)
            if rows > 0:
                region[y0:y0 + rows] = self._text(text, bw, self.line_h)[:rows]
        for j, name in enumerate(views):      # view labels, bottom left of each view
            label = "chase" if name == "tracking" else name
            lw, lh = 8 * len(label) + 12, self.line_h + 4
            patch = frame[p.height - lh:, j * p.width:j * p.width + lw]
            patch[...] = self._text(label, lw, lh)[:patch.shape[0], :patch.shape[1]]


# ------------------------------------------------------------------ encoding off the loop's thread
YUV_TILE = 32       # pixels: the width of the 2-row tiles compared with the previous frame


@njit(cache=True, nogil=True)
def _rgb_to_yuv420(rgb, out, prev, first):
    """BT.601 limited-range YUV 4:2:0 planes of an H x W x 3 image (H, W even) into ``out``
    (H * W * 3 / 2 bytes: Y, then U and V at half resolution from each 2 x 2 block's mean), the
    conversion ffmpeg applies to rgb24 input; done here, in the encoder's thread, it spares
    ffmpeg's process about half its time per frame. Fixed point, 16 fractional bits.

    Unless ``first``, ``out`` holds the conversion of ``prev`` (the previous frame): only the tiles
    of 2 rows x ``YUV_TILE`` pixels that differ from it are converted again (most of a frame is the
    overview's static scene and the repeated chase view; the comparison is a byte-wise OR of XORs
    the compiler vectorises), and ``prev`` is updated to ``rgb``."""
    h, w = rgb.shape[0], rgb.shape[1]
    hw = h * w
    w2 = w // 2
    q = (h // 2) * w2
    words = w % 8 == 0            # rows and tiles start on 8-byte boundaries: compare 8 bytes at a time
    a8 = rgb.reshape(hw * 3)
    p8 = prev.reshape(hw * 3)
    a64 = a8[:hw * 3 // 8 * 8].view(np.uint64)
    p64 = p8[:hw * 3 // 8 * 8].view(np.uint64)
    for i in range(0, h, 2):
        for t0 in range(0, w, YUV_TILE):
            t1 = min(w, t0 + YUV_TILE)
            if not first:
                same = True
                for di in range(2):
                    k0 = ((i + di) * w + t0) * 3
                    k1 = ((i + di) * w + t1) * 3
                    if words:
                        acc = np.uint64(0)
                        for k in range(k0 // 8, k1 // 8):
                            acc |= a64[k] ^ p64[k]
                        same = acc == 0
                    else:
                        for k in range(k0, k1):
                            if a8[k] != p8[k]:
                                same = False
                                break
                    if not same:
                        break
                if same:
                    continue
            for j in range(t0, t1, 2):
                rs = 0
                gs = 0
                bs = 0
                for di in range(2):
                    for dj in range(2):
                        r = np.int32(rgb[i + di, j + dj, 0])
                        g = np.int32(rgb[i + di, j + dj, 1])
                        b = np.int32(rgb[i + di, j + dj, 2])
                        out[(i + di) * w + j + dj] = np.uint8((16829 * r + 33039 * g + 6416 * b + 1081344) >> 16)
                        rs += r
                        gs += g
                        bs += b
                        prev[i + di, j + dj, 0] = rgb[i + di, j + dj, 0]
                        prev[i + di, j + dj, 1] = rgb[i + di, j + dj, 1]
                        prev[i + di, j + dj, 2] = rgb[i + di, j + dj, 2]
                m = (i // 2) * w2 + j // 2
                # the block sums are 4x the means: coefficients / 4, offsets 128.5 (rounded)
                u = (-2428 * rs - 4767 * gs + 7196 * bs + 8421376) >> 16
                v = (7196 * rs - 6026 * gs - 1170 * bs + 8421376) >> 16
                out[hw + m] = np.uint8(min(255, max(0, u)))
                out[hw + q + m] = np.uint8(min(255, max(0, v)))


class _Encoder:
    """H.264 encoding in a thread fed through a bounded queue, so the loop only copies each frame.

    The queue holds at most ``queue_frames`` images (the loop waits when the encoder falls that far
    behind). A failure of ffmpeg is kept and raised by :meth:`close` as a ConfigError; frames sent
    after it are dropped.
    """

    def __init__(self, path: Path, params: VideoParams):
        import queue
        import threading

        self.path = path
        self.params = params
        self.error: ConfigError | None = None
        self._queue: "queue.Queue" = queue.Queue(maxsize=params.queue_frames)
        self._thread = threading.Thread(target=self._work, name=f"video-encoder {path.name}", daemon=True)
        self._thread.start()

    def _command(self) -> list[str]:
        import imageio_ffmpeg

        p = self.params
        w, h = p.frame_size
        return [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "yuv420p",
                "-s", f"{w}x{h}", "-r", str(p.fps), "-i", "-", "-an", "-vcodec", p.codec, "-pix_fmt", "yuv420p",
                "-crf", str(p.crf), "-preset", p.preset, "-threads", str(p.encoder_threads),
                *(["-movflags", "+faststart"] if self.path.suffix.lower() in (".mp4", ".mov") else []),
                str(self.path)]

    def _work(self) -> None:
        """Run ffmpeg on a pipe (its exit status checked: imageio-ffmpeg's writer ignores it, so a
        short video from an encoder that never started went unnoticed)."""
        import subprocess

        proc = None
        item = ()
        try:
            proc = subprocess.Popen(self._command(), stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE)
            w, h = self.params.frame_size
            yuv = np.empty(w * h * 3 // 2, dtype=np.uint8)
            prev = np.empty((h, w, 3), dtype=np.uint8)
            first = True
            while (item := self._queue.get()) is not None:
                frame, count = item
                _rgb_to_yuv420(frame, yuv, prev, first)
                first = False
                for _ in range(count):
                    proc.stdin.write(yuv.data)
            proc.stdin.close()
            if proc.wait() != 0:
                raise RuntimeError(f"ffmpeg exit status {proc.returncode}")
        except Exception as exc:  # noqa: BLE001 - OSError, BrokenPipeError, a failed exit: all say the same
            said = ""
            if proc is not None:
                proc.kill()
                proc.wait()
                said = proc.stderr.read().decode("utf-8", "replace").strip()
            first = (said.splitlines() or str(exc).strip().splitlines() or [type(exc).__name__])[0]
            self.error = ConfigError(f"{self.path}: the video encoder failed ({first})")
            while item is not None:     # keep draining so that the loop never blocks on a full queue
                item = self._queue.get()
        finally:
            if proc is not None:
                proc.stderr.close()

    def put(self, frame: np.ndarray, count: int) -> None:
        if self.error is None and self._thread.is_alive():
            self._queue.put((frame.copy(), count))

    def close(self) -> None:
        """Wait for every queued frame to be encoded; the encoder's error, if any, as a ConfigError."""
        if self._thread.is_alive():
            self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise self.error


class VideoRecorder:
    """Renders frames of a run at ``params.fps`` of simulated time into an H.264 file.

    Call ``due(data.time)`` at the control (or physics) rate and ``capture(data, ...)``
    when it is true; a call that skipped frame times (the caller ticks slower than
    ``fps``) writes the current image for each of them, so the video always runs at
    simulated speed. ``close(final_data=data)`` adds the frames up to the run's end:
    a run of T seconds then has ``ceil(T * fps)`` frames.

    The overview's walls, floor and static obstacles are rendered once (MuJoCo, static
    category only); each frame copies that image and draws the moving parts on it in
    numpy (:class:`Projection` of the overview camera). The chase view is rendered by
    MuJoCo every ``chase_every`` frames at ``1 / chase_scale`` of its size and scaled up by
    pixel repetition; frames in between repeat it. Encoding runs in a thread.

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
        self._max_geom = int(model.ngeom + model.nsite + model.ncam + model.nlight + 2 * model.nbody + 200 + budget)
        self._views = views
        self._chase = None
        self._plane_slots: dict[int, list[int]] = {}
        if "tracking" in views:
            s = params.chase_scale
            self._chase = self._renderer(params.width // s, params.height // s)
            self._chase.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(params.shadows)
        self._cull = _FrustumCull(model, params)
        self._geom_type = mujoco.mjtGeom.mjGEOM_LINE if params.line_style == "line" else mujoco.mjtGeom.mjGEOM_CAPSULE
        self._eye = np.eye(3).ravel()
        self._zero = np.zeros(3)
        self._plan_rgba = np.asarray(params.plan_rgba, dtype=np.float32)
        self._trail_rgba = np.asarray(params.trail_rgba, dtype=np.float32)
        self._plan_src: np.ndarray | None = None
        self._plan_pts = np.zeros((0, 3))
        self._no_plan = np.zeros((0, 3))
        self._trail_done = np.zeros((0, 2))   # simplified trail up to raw point self._trail_j
        self._trail_j = 0
        self._trail_list: tuple[np.ndarray, list | None, int] = (np.zeros((0, 2)), None, 0)
        self._frame = np.empty((params.height, params.frame_size[0], 3), dtype=np.uint8)
        self._background: np.ndarray | None = None     # the overview's static scene, rendered once
        self._moving: _MovingParts | None = None
        self._chase_frame = -1         # frame index of the chase view's last render
        self.chase_renders = 0
        self._hud = _Hud(model, params) if params.overlay else None
        self._encoder: _Encoder | None = None
        self._next = 0               # index of the next frame to write
        self.frames = 0
        self._closed = False

    def _renderer(self, width: int, height: int):
        """A MuJoCo Renderer of ``width`` x ``height`` without MSAA and with the floor's rendering grid
        at ``floor_grid_m`` (MuJoCo draws a plane as quads of its third size, 5 cm in the generated
        worlds: hundreds of thousands of quads that cost most of the frame and show nothing more;
        the grid is read when the GL context is made, so the model's values are restored after and
        :meth:`_match_planes` gives the scene's plane geoms the same size, which places their texture)."""
        mj, model, p = self._mj, self.model, self.params
        planes = np.flatnonzero(model.geom_type == mj.mjtGeom.mjGEOM_PLANE)
        grid = model.geom_size[planes, 2].copy()
        samples = int(model.vis.quality.offsamples)
        model.vis.quality.offsamples = p.multisamples
        if p.floor_grid_m > 0:
            model.geom_size[planes, 2] = np.maximum(grid, p.floor_grid_m)
        try:
            return mj.Renderer(model, height=height, width=width, max_geom=self._max_geom)
        except Exception as exc:  # the GL layer raises assorted types (ImportError, RuntimeError, GLError)
            gl = os.environ.get("MUJOCO_GL", "") or "unset"
            raise ConfigError(f"offscreen rendering is unavailable (MUJOCO_GL={gl}: {str(exc).splitlines()[0]}); "
                              "set MUJOCO_GL=egl (or osmesa) before Python starts, or call "
                              "gpp_sim.observers.video.ensure_gl_backend() before importing mujoco") from None
        finally:
            model.vis.quality.offsamples = samples
            model.geom_size[planes, 2] = grid

    def _match_planes(self, scene) -> None:
        """Give the scene's plane geoms the rendering grid their GL meshes were made with (their
        places in the scene are found once: ``mjv_updateScene`` adds the model's geoms in order)."""
        grid = self.params.floor_grid_m
        if grid <= 0:
            return
        plane = self._mj.mjtGeom.mjGEOM_PLANE
        geoms = scene.geoms
        idx = self._plane_slots.get(id(scene))
        if idx is None or any(i >= scene.ngeom or geoms[i].type != plane for i in idx):
            idx = self._plane_slots[id(scene)] = [i for i in range(scene.ngeom) if geoms[i].type == plane]
        for i in idx:
            g = geoms[i]
            if g.size[2] < grid:
                g.size[2] = grid

    @property
    def _scene(self):
        """The chase view's MuJoCo scene (None without a chase view)."""
        return None if self._chase is None else self._chase.scene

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

    def _trail_array(self, xy):
        """``xy`` as an array; a Python list that grew since the last call (the loop's trail) is
        converted only in its new items, as converting thousands of points each frame would cost."""
        if not isinstance(xy, list):
            return xy
        buf, src, n = self._trail_list
        if src is not xy or len(xy) < n or n == 0:
            buf, n = np.zeros((0, 2)), 0
        if len(xy) > n:
            new = np.asarray(xy[n:], dtype=np.float64).reshape(len(xy) - n, -1)[:, :2]
            buf = np.vstack([buf, new])
        self._trail_list = (buf, xy, len(xy))
        return buf

    def _trail_points(self, a: np.ndarray) -> np.ndarray:
        """The trail (N x 2, finite) simplified incrementally for the chase view's geoms: the caller's
        trail only grows, so points up to the last simplified one are kept from the previous frame and
        only the new ones are processed."""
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
        else:
            width = max(1.0, width / self.params.chase_scale)   # pixels of the smaller render
        base = sc.ngeom
        geoms = sc.geoms
        for i in range(n):
            g = geoms[base + i]
            mj.mjv_initGeom(g, kind, self._zero, self._zero, self._eye, rgba)
            mj.mjv_connector(g, kind, width, pts[i], pts[i + 1])
        sc.ngeom = base + n

    def _overview_background(self, data, cid: int) -> np.ndarray:
        """The overview camera's image of the static scene (world-body geoms: floor, walls, obstacles)."""
        mj, p = self._mj, self.params
        r = self._renderer(p.width, p.height)
        try:
            r.scene.flags[mj.mjtRndFlag.mjRND_SHADOW] = bool(p.shadows)
            cam = mj.MjvCamera()
            cam.type = mj.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = cid
            mj.mjv_updateScene(self.model, data, mj.MjvOption(), None, cam, mj.mjtCatBit.mjCAT_STATIC, r.scene)
            self._match_planes(r.scene)
            return r.render().copy()
        finally:
            r.close()

    def _render_views(self, data, plan_pts: np.ndarray, trail: np.ndarray) -> np.ndarray:
        p = self.params
        w = p.width
        for j, cid in enumerate(self._cam_ids):
            view = self._frame[:, j * w:(j + 1) * w]
            if self._views[j] == "overview":
                if self._background is None:
                    self._background = self._overview_background(data, cid)
                    self._moving = _MovingParts(self.model, p, Projection.of_camera(self.model, data, cid, w, p.height),
                                                self._background)
                self._moving.draw(view, data, plan_pts, trail)
                continue
            if p.chase_every > 1 and self._chase_frame >= 0 and self._next - self._chase_frame < p.chase_every:
                continue        # the chase view is kept from its last render
            self._chase_frame = self._next
            self.chase_renders += 1
            self._chase.update_scene(data, camera=cid)
            self._match_planes(self._chase.scene)
            self._cull.apply(self._chase.scene, p.width / p.height)
            self._add_polyline(plan_pts, self._plan_rgba)
            self._add_polyline(self._trail_points(trail), self._trail_rgba)
            small = self._chase.render()
            s = p.chase_scale
            if s == 1:
                view[...] = small
            else:                        # each pixel to an s x s block: widened once, then each row s times
                wide = small.repeat(s, axis=1)
                for dy in range(s):
                    view[dy::s] = wide
        return self._frame

    def render(self, data, *, plan_xy: np.ndarray | None = None, trail_xy: np.ndarray | None = None) -> np.ndarray:
        """The frame for ``data`` as an (H, W, 3) uint8 array (a view reused by the next call)."""
        if plan_xy is None:
            plan_pts = self._no_plan
        else:
            src = np.asarray(plan_xy)
            if self._plan_src is None or self._plan_src.shape != src.shape or not np.array_equal(self._plan_src, src):
                if self._hud is not None and self._plan_src is not None:
                    self._hud.replans += 1
                self._plan_src = src.copy()
                simple = simplify_polyline(_xy(src, "plan"), self.params.simplify_tolerance_m)
                self._plan_pts = self._lift(thin_polyline(simple, self.params.max_plan_segments))
            plan_pts = self._plan_pts
        trail = np.zeros((0, 2)) if trail_xy is None else _xy(self._trail_array(trail_xy), "trail")
        frame = self._render_views(data, plan_pts, trail)
        if self._hud is not None:
            self._hud.draw(frame, data, self._views)
        return frame

    # ------------------------------------------------------------ output
    def _write(self, frame: np.ndarray, count: int) -> None:
        if self._encoder is None:
            self._encoder = _Encoder(self.path, self.params)
        self._encoder.put(frame, count)
        self.frames += count

    def _due_count(self, t: float, *, inclusive: bool) -> int:
        """Number of frames not yet written whose time is <= t (inclusive) or < t."""
        return max(0, self._last_frame(t, inclusive=inclusive) + 1 - self._next)

    def capture(self, data, *, plan_xy: np.ndarray | None = None, trail_xy: np.ndarray | None = None) -> int:
        """Render ``data`` for every frame due by ``data.time``; the number of frames written (0: none due)."""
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
        """Finish the file (waits for the encoder); returns the number of frames written. Idempotent.

        With ``final_data`` (the run's last state), frames due before its time that
        the loop did not reach are rendered from it first. An encoder failure is raised
        here as a ConfigError.
        """
        if self._closed:
            return self.frames
        try:
            if final_data is not None:
                n = self._due_count(final_data.time, inclusive=False)
                if n:
                    self._write(self.render(final_data, plan_xy=plan_xy, trail_xy=trail_xy), n)
                    self._next += n
            if self._encoder is not None:
                self._encoder.close()
        finally:
            self._encoder = None
            if self._chase is not None:
                self._chase.close()
            self._closed = True
        return self.frames

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
