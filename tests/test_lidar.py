"""LDS-01 lidar: ranges against analytic distances to known walls, limits, noise, self-exclusion."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.world.lidar import Lidar, LidarParams
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.world.robot import RobotHandles
from gpp_sim.world.scene import WorldParams, build_plane_model, build_world_model

RES = 0.05


def room_map():
    """A closed room: interior x in [0.5, 3.5), y in [0.5, 2.5) (walls one cell thick outside it)."""
    data = np.zeros((60, 80), np.int8)  # 4 m x 3 m at 0.05 m
    data[9, 9:71] = data[50, 9:71] = 100
    data[9:51, 9] = data[9:51, 70] = 100
    return OccupancyMap.from_array(data, resolution=RES, origin=(0.0, 0.0))


INTERIOR = (0.5, 3.5, 0.5, 2.5)  # x0, x1, y0, y1 of the walls' inner faces


def ray_to_rectangle(px, py, angles, box):
    """Distance from (px, py) inside an axis-aligned rectangle to its boundary along each angle."""
    x0, x1, y0, y1 = box
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (x1 - px) / c, np.where(c < 0, (x0 - px) / c, np.inf))
        ty = np.where(s > 0, (y1 - py) / s, np.where(s < 0, (y0 - py) / s, np.inf))
    return np.minimum(tx, ty)


def placed(occ, pose):
    model = build_world_model(occ, WorldParams(wall_tolerance=0.0), start=pose)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.mark.parametrize("pose", [(2.0, 1.5, 0.0), (1.3, 1.1, 0.7), (2.6, 1.9, -2.4)])
def test_scan_matches_analytic_room_distances(pose):
    model, data = placed(room_map(), pose)
    lidar = Lidar(model, LidarParams(noise_std=0.0))
    scan = lidar.scan(data)
    x, y, yaw = pose
    ox, oy = x - 0.032 * math.cos(yaw), y - 0.032 * math.sin(yaw)   # site 0.032 m behind the axle
    assert scan.origin[:2] == pytest.approx([ox, oy], abs=1e-9)
    assert scan.origin[2] == pytest.approx(0.182, abs=1e-3)
    expected = ray_to_rectangle(ox, oy, scan.angles + yaw, INTERIOR)
    ok = expected <= 3.5
    assert np.isfinite(scan.ranges[ok]).all()
    assert np.abs(scan.ranges[ok] - expected[ok]).max() < 0.01
    assert np.abs(scan.ranges[ok] - expected[ok]).max() < 1e-6  # exact geometry, noise off
    assert np.isinf(scan.ranges[expected > 3.5 + 1e-6]).all()
    pts = scan.points_world()
    assert len(pts) == ok.sum()


def test_wall_at_known_distance_ahead():
    model, data = placed(room_map(), (1.5, 1.5, 0.0))
    scan = Lidar(model, LidarParams(noise_std=0.0)).scan(data)
    assert scan.ranges[0] == pytest.approx(3.5 - (1.5 - 0.032), abs=0.01)   # +x wall face at 3.5
    assert scan.ranges[180] == pytest.approx((1.5 - 0.032) - 0.5, abs=0.01)  # -x wall face at 0.5
    assert scan.ranges[90] == pytest.approx(1.0, abs=0.01)                   # +y wall face at 2.5


def test_robot_never_sees_itself_and_open_space_is_inf():
    model = build_plane_model(start=(0.0, 0.0, 0.3))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # the site sits inside the robot's own lidar collision cylinder: any self-hit would be ~0.035 m
    scan = Lidar(model, LidarParams(noise_std=0.0, range_min=0.0)).scan(data)
    assert np.isinf(scan.ranges).all()


def test_range_limits():
    model, data = placed(room_map(), (0.65, 1.5, 0.0))     # -x wall 0.65-0.032-0.5 = 0.118 m away
    scan = Lidar(model, LidarParams(noise_std=0.0)).scan(data)
    assert np.isinf(scan.ranges[180])
    near = Lidar(model, LidarParams(noise_std=0.0, range_min=0.05)).scan(data)
    assert near.ranges[180] == pytest.approx(0.118, abs=1e-6)
    short = Lidar(model, LidarParams(noise_std=0.0, range_max=1.0)).scan(data)
    assert np.isinf(short.ranges[0]) and np.isfinite(short.ranges[90])


def test_noise_is_gaussian_and_seeded():
    model, data = placed(room_map(), (2.0, 1.5, 0.0))
    truth = Lidar(model, LidarParams(noise_std=0.0)).scan(data).ranges
    a = Lidar(model, LidarParams(seed=3))
    b = Lidar(model, LidarParams(seed=3))
    c = Lidar(model, LidarParams(seed=4))
    sa, sb, sc = a.scan(data).ranges, b.scan(data).ranges, c.scan(data).ranges
    assert np.array_equal(sa, sb) and not np.array_equal(sa, sc)
    errs = np.concatenate([a.scan(data).ranges - truth for _ in range(40)])
    errs = errs[np.isfinite(errs)]
    assert abs(errs.mean()) < 0.002
    assert errs.std() == pytest.approx(0.01, rel=0.1)
    a.reset()
    assert np.array_equal(a.scan(data).ranges, sb)


def test_noise_is_the_seeded_sequence_drawn_scan_by_scan():
    """Scan k's noise is the k-th ``normal(0, noise_std, samples)`` draw of the seeded generator,
    across the lidar's noise blocks and after a reset mid-block (the sequence restarts)."""
    model, data = placed(room_map(), (2.0, 1.5, 0.0))
    truth = Lidar(model, LidarParams(noise_std=0.0)).scan(data).ranges
    lidar = Lidar(model, LidarParams(seed=5, noise_std=0.02))
    ok = np.isfinite(truth)
    assert ok.sum() > 300
    for restart in (False, True):
        rng = np.random.default_rng(5)
        for k in range(2 * Lidar.NOISE_BLOCK + 3):
            noise = rng.normal(0.0, 0.02, 360)
            expect = np.where(ok, truth + noise, np.inf)
            expect[(expect < 0.12) | (expect > 3.5)] = np.inf
            np.testing.assert_array_equal(lidar.scan(data).ranges, expect)
            if restart and k == 5:
                break
        lidar.reset()


def test_scan_follows_robot_tilt():
    model, data = placed(room_map(), (2.0, 1.5, 0.0))
    h = RobotHandles.from_model(model)
    # pitch the base nose-down by 10 degrees about its y axis: forward rays dip towards the floor
    q = np.array([math.cos(math.radians(5)), 0.0, math.sin(math.radians(5)), 0.0])
    data.qpos[h.free_qpos + 3:h.free_qpos + 7] = q
    data.qpos[h.free_qpos + 2] = 0.05
    mujoco.mj_forward(model, data)
    scan = Lidar(model, LidarParams(noise_std=0.0)).scan(data)
    rot = data.site_xmat[h.lidar_site].reshape(3, 3)
    assert np.allclose(scan.rotation, rot)
    z0 = scan.origin[2]
    drop = math.sin(math.radians(10))  # range along a ray 10 deg below horizontal to z = 0
    assert scan.ranges[0] == pytest.approx(z0 / drop, abs=0.01)   # hits the floor first


def test_params_validated():
    for kw in ({"samples": 0}, {"range_min": 4.0}, {"noise_std": -1.0}, {"rate_hz": 0.0}, {"geomgroups": (7,)}):
        with pytest.raises(ConfigError):
            LidarParams(**kw)
    p = LidarParams()
    assert p.samples == 360 and p.angle_increment == pytest.approx(math.radians(1.0))
    assert p.period == pytest.approx(0.2)
