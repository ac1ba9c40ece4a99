"""LDS-01 laser scanner model: 360 rays from the robot's ``lidar`` site, cast as one ``mj_multiRay``.

The rays are cast by :class:`gpp_sim.world.raycast.RayCaster`, which gives ``mj_multiRay``'s
distances (the same arithmetic) while testing each geom only against the rays that can
reach it.

Rays see geom groups 0 and 1 only (floor, walls and other scene geoms); the robot's
own geoms live in groups 2 and 3 and its base body is excluded as well, so the scan
never hits the robot. Ray directions follow the site's orientation (a tilted
robot scans a tilted plane). Readings get seeded Gaussian noise; a reading outside
[range_min, range_max] or without a hit is ``inf`` (as a ROS ``LaserScan`` reports
no return).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..kernels import njit
from .raycast import RayCaster
from .robot import BASE_BODY, LIDAR_SITE


@dataclass(frozen=True)
class LidarParams:
    """LDS-01 figures (ROBOTIS e-manual): 360 samples over 360 deg, 0.12-3.5 m, 5 Hz."""

    samples: int = 360
    angle_min: float = 0.0                  # rad, first ray, counter-clockwise from the site's x axis
    angle_max: float = 2.0 * math.pi * (359.0 / 360.0)
    range_min: float = 0.12
    range_max: float = 3.5
    noise_std: float = 0.01                 # m, Gaussian, 0 turns noise off
    rate_hz: float = 5.0
    seed: int = 0
    site: str = LIDAR_SITE
    geomgroups: tuple[int, ...] = (0, 1)    # geom groups the rays can hit

    def __post_init__(self) -> None:
        if not isinstance(self.samples, int) or self.samples < 1:
            raise ConfigError(f"lidar samples must be an integer >= 1, got {self.samples!r}")
        if not (0.0 <= self.range_min < self.range_max and math.isfinite(self.range_max)):
            raise ConfigError(f"lidar needs 0 <= range_min < range_max, got {self.range_min}, {self.range_max}")
        if not (self.noise_std >= 0.0 and math.isfinite(self.noise_std)):
            raise ConfigError(f"lidar noise_std must be >= 0, got {self.noise_std!r}")
        if not self.rate_hz > 0:
            raise ConfigError(f"lidar rate_hz must be > 0, got {self.rate_hz!r}")
        if any(g not in range(6) for g in self.geomgroups):
            raise ConfigError(f"lidar geomgroups must be in 0..5, got {self.geomgroups!r}")

    @property
    def angles(self) -> np.ndarray:
        if self.samples == 1:
            return np.array([self.angle_min])
        return np.linspace(self.angle_min, self.angle_max, self.samples)

    @property
    def angle_increment(self) -> float:
        return 0.0 if self.samples == 1 else (self.angle_max - self.angle_min) / (self.samples - 1)

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def cutoff(self) -> float:
        """Rays ignore geoms farther than this (m); a little beyond range_max so noise near it is honest."""
        return self.range_max + 1.0


@dataclass(frozen=True, eq=False)
class LidarScan:
    """One scan: ``ranges`` (m, ``inf`` for no return) at ``angles`` (rad, sensor frame);
    ``range_max`` the sensor's (a LaserScan's field: what an ``inf_is_valid`` obstacle layer
    reads a no-return ray as; ``inf`` when unknown)."""

    time: float
    angles: np.ndarray
    ranges: np.ndarray
    origin: np.ndarray        # world position of the scan origin
    rotation: np.ndarray      # 3x3 world orientation of the sensor frame
    range_max: float = math.inf

    def points_world(self) -> np.ndarray:
        """Hit points (N, 3) in world coordinates, valid returns only."""
        ok = np.isfinite(self.ranges)
        a, r = self.angles[ok], self.ranges[ok]
        local = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)])
        return self.origin + local @ self.rotation.T


class Lidar:
    """Scanner bound to one compiled model; owns its noise generator (seeded, reproducible)."""

    #: scans' noise drawn at once: the generator's sequence is the same as drawn scan by scan
    #: (row k of a block is what the k-th ``normal(0, std, samples)`` call would give), and one
    #: draw of 16 rows costs about what one row did
    NOISE_BLOCK = 16

    def __init__(self, model, params: LidarParams = LidarParams(), *, scene=None):
        """``scene``: optional ``(origin, data) -> (model, data)`` giving the world to cast into (a
        collision pool's ray model when ``model`` holds only the walls near the robot); the site pose
        and the ``data`` passed to :meth:`scan` stay those of ``model``."""
        import mujoco

        self.params = params
        self._model = model
        self._scene = scene
        self._site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, params.site)
        if self._site < 0:
            raise ConfigError(f"model has no site '{params.site}' for the lidar")
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BASE_BODY)
        self._exclude = int(model.site_bodyid[self._site] if body < 0 else body)
        self._angles = params.angles
        self._angles.flags.writeable = False   # every scan shares it (the cost maps know it by identity)
        self._local = np.column_stack([np.cos(self._angles), np.sin(self._angles), np.zeros(params.samples)])
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[list(params.geomgroups)] = 1
        self._vec = np.empty((params.samples, 3))
        self._dist = np.empty(params.samples)
        self._geomid = np.empty(params.samples, dtype=np.int32)
        self._casters: dict[int, RayCaster] = {}
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Restart the noise sequence (from ``params.seed`` unless given)."""
        self._rng = np.random.default_rng(self.params.seed if seed is None else seed)
        self._noise = np.empty((0, self.params.samples))
        self._noise_row = 0

    def _next_noise(self) -> np.ndarray:
        """The next scan's range noise, ``normal(0, noise_std, samples)`` of the seeded sequence."""
        if self._noise_row == self._noise.shape[0]:
            self._noise = self._rng.normal(0.0, self.params.noise_std, (self.NOISE_BLOCK, self.params.samples))
            self._noise_row = 0
        row = self._noise[self._noise_row]
        self._noise_row += 1
        return row

    def scan(self, data) -> LidarScan:
        """Cast all rays from the site's current pose (kinematics must be up to date)."""
        p = self.params
        origin = data.site_xpos[self._site].copy()
        rot = data.site_xmat[self._site].reshape(3, 3).copy()
        m, d = self._scene(origin, data) if self._scene is not None else (self._model, data)
        caster = self._casters.get(id(m))
        if caster is None or caster.model is not m:
            caster = self._casters[id(m)] = RayCaster(m, self._groups, self._exclude)
        caster.cast(d, origin, self._vec, self._local, p.angle_increment, p.cutoff,
                    self._geomid, self._dist, rotation=rot)
        ranges = np.empty(p.samples)
        noisy = p.noise_std > 0.0
        _readings(self._dist, self._geomid, self._next_noise() if noisy else self._dist,
                  noisy, p.range_min, p.range_max, ranges)
        return LidarScan(float(data.time), self._angles, ranges, origin, rot, p.range_max)


@njit(cache=True)
def _readings(dist, geomid, noise, noisy, range_min, range_max, out):
    """The scan's readings into ``out``: each ray's distance (plus its ``noise`` when ``noisy``),
    ``inf`` without a hit or outside [range_min, range_max]."""
    for k in range(dist.shape[0]):
        r = dist[k] + noise[k] if noisy else dist[k]
        out[k] = r if geomid[k] >= 0 and range_min <= r <= range_max else np.inf
