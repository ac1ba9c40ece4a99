"""The lidar's ray caster against MuJoCo's own mj_multiRay, ray for ray, on real scenes.

Oracle: ``mj_multiRay`` with the same groups, body exclusion and cutoff. The caster must
give the same hit / no-hit and the same distance bit for bit (it uses MuJoCo's arithmetic),
level and tilted, in the collision pool's ray model and in the full-wall world, with
boxes at a yaw, cylinders and actors in the scene.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from gpp_sim.world.lidar import LidarParams
from gpp_sim.world.obstacles import Actor, Obstacle
from gpp_sim.world.raycast import RayCaster
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.sim import SimWorld

LP = LidarParams()


def _scene(pool: bool):
    w = SimWorld.from_map(maps_dir() / "hospital.yaml", {"collision_pool": pool})
    pairs = random_pairs(w.occ, 3, seed=5, min_clearance=0.3, min_distance=4.0, costmap=w.costmap)
    obstacles = []
    for k, (s, g) in enumerate(pairs):
        mx, my = 0.5 * (s[0] + g[0]), 0.5 * (s[1] + g[1])
        obstacles.append(Obstacle(shape="box", pos=(mx, my), size=(0.3, 0.5), yaw=0.4 * k + 0.3))
        obstacles.append(Obstacle(shape="cylinder", pos=(mx + 0.6, my), radius=0.15))
    actors = [Actor(radius=0.25, speed=0.5, waypoints=((pairs[0][0][0] + 0.8, pairs[0][0][1]),
                                                        (pairs[0][0][0] + 1.5, pairs[0][0][1])))]
    return w.with_scene(obstacles=tuple(obstacles), actors=tuple(actors)), pairs


def _tilt(data, angle: float, axis=(1.0, 0.3, 0.0)) -> None:
    q, dq = data.qpos[3:7].copy(), np.zeros(4)
    mujoco.mju_axisAngle2Quat(dq, np.asarray(axis, float) / np.linalg.norm(axis), angle)
    mujoco.mju_mulQuat(data.qpos[3:7], dq, q)


@pytest.mark.parametrize("pool", [True, False])
def test_caster_gives_mj_multiray_distances_bit_for_bit(pool):
    world, pairs = _scene(pool)
    groups = np.zeros(6, np.uint8)
    groups[list(LP.geomgroups)] = 1
    local = np.column_stack([np.cos(LP.angles), np.sin(LP.angles), np.zeros(LP.samples)])
    exclude = world.handles.base_body
    site = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_SITE, LP.site)
    hits = compared = 0
    for start, goal in pairs:
        for pose in (start, goal, (start[0] + 0.6, start[1], 0.3)):
            for tilt in (0.0, 0.02, 0.4, 1.3):  # level, rocking, tipped, near vertical (falls back)
                data = mujoco.MjData(world.model)
                world.handles.set_pose(world.model, data, *pose)
                world.place_actors(data, [(pose[0] + 1.0, pose[1] + 0.2)])  # an actor in view
                if tilt:
                    _tilt(data, tilt)
                mujoco.mj_forward(world.model, data)
                origin = data.site_xpos[site].copy()
                vec = local @ data.site_xmat[site].reshape(3, 3).T
                m, d = world.ray_scene(origin, data) if pool else (world.model, data)
                g_mj, d_mj = np.empty(LP.samples, np.int32), np.empty(LP.samples)
                mujoco.mj_multiRay(m, d, origin, vec.ravel(), groups, 1, exclude, g_mj, d_mj, None,
                                   LP.samples, LP.cutoff)
                g_rc, d_rc = np.full(LP.samples, 7, np.int32), np.full(LP.samples, 9.0)
                caster = RayCaster(m, groups, exclude)
                assert caster.eligible() is not None   # boxes, cylinders and the floor: cast by the caster itself
                caster.cast(d, origin, vec, local, LP.angle_increment, LP.cutoff, g_rc, d_rc)
                np.testing.assert_array_equal(g_rc >= 0, g_mj >= 0)
                both = g_mj >= 0
                np.testing.assert_array_equal(d_rc[both], d_mj[both])
                np.testing.assert_array_equal(g_rc[both], g_mj[both])
                # the lidar's call: the rays turned by the site's rotation inside the cast (the
                # fallback to mj_multiRay, near vertical, casts the rays so filled)
                rot = data.site_xmat[site].reshape(3, 3).copy()
                vec_k, g_k, d_k = np.full_like(vec, 5.0), np.full(LP.samples, 7, np.int32), np.full(LP.samples, 9.0)
                caster.cast(d, origin, vec_k, local, LP.angle_increment, LP.cutoff, g_k, d_k, rotation=rot)
                np.testing.assert_allclose(vec_k, vec, rtol=0.0, atol=1e-15)
                mujoco.mj_multiRay(m, d, origin, vec_k.ravel(), groups, 1, exclude, g_mj, d_mj, None,
                                   LP.samples, LP.cutoff)
                np.testing.assert_array_equal(g_k, g_mj)
                np.testing.assert_array_equal(d_k[g_mj >= 0], d_mj[g_mj >= 0])
                hits += int(both.sum())
                compared += LP.samples
    assert hits > 0.5 * compared   # the scenes are seen, not mostly empty space


def test_caster_falls_back_to_mj_multiray_for_a_geom_type_it_lacks():
    xml = """<mujoco><worldbody><geom type="plane" size="5 5 0.1"/>
      <geom name="cap" type="capsule" fromto="1 -1 0.2 1 1 0.2" size="0.1"/>
      <geom name="box" type="box" pos="-1 0 0.2" size="0.1 0.5 0.3"/></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    groups = np.ones(6, np.uint8)
    caster = RayCaster(m, groups, -1)
    assert caster.eligible() is None
    a = np.linspace(0, 2 * math.pi, 36, endpoint=False)
    local = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    origin = np.array([0.0, 0.0, 0.2])
    g, dist = np.empty(36, np.int32), np.empty(36)
    caster.cast(d, origin, local, local, a[1] - a[0], 10.0, g, dist)
    assert dist[0] == pytest.approx(0.9) and g[0] == 1          # the capsule's side, straight ahead
    assert dist[18] == pytest.approx(0.9) and g[18] == 2        # the box's face behind
