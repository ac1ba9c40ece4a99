"""Map -> MuJoCo world: wall cover read back from the compiled model, worlds compile and step."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy import ndimage

from gpp_sim.errors import ConfigError, MapError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.world.robot import RobotHandles
from gpp_sim.world.scene import (OVERVIEW_CAMERA, WALL_GROUP, WorldParams, build_world_model, cover_rectangles,
                           home_pose, load_world, map_yaml_files, wall_geom_ids, world_file_text, write_world)

from mujoco_checks import step_random_controls, warning_count

ROOT = Path(__file__).resolve().parents[1]


def centres_inside_walls(model, occ) -> np.ndarray:
    """Read-back oracle: bool [H, W], cell centre inside some wall geom of the compiled model.

    Each box is tested against the cell centres inside its world-axis bounding box.
    """
    f = occ.frame
    res = f.resolution
    inside = np.zeros((f.height, f.width), dtype=bool)
    rot = np.zeros(9)
    for g in wall_geom_ids(model):
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        r = rot.reshape(3, 3)
        pos, size = model.geom_pos[g], model.geom_size[g]
        ext = np.abs(r) @ size
        c0 = max(0, int(np.floor((pos[0] - ext[0] - f.origin_x) / res)) - 1)
        c1 = min(f.width, int(np.ceil((pos[0] + ext[0] - f.origin_x) / res)) + 1)
        r0 = max(0, int(np.floor((pos[1] - ext[1] - f.origin_y) / res)) - 1)
        r1 = min(f.height, int(np.ceil((pos[1] + ext[1] - f.origin_y) / res)) + 1)
        if c0 >= c1 or r0 >= r1:
            continue
        rows, cols = np.mgrid[r0:r1, c0:c1]
        x, y = f.cell_to_world(rows.ravel(), cols.ravel())
        pts = np.column_stack([x, y, np.full(x.size, 0.01)])
        local = (pts - pos) @ r
        hit = np.all(np.abs(local) <= size + 1e-9, axis=1).reshape(rows.shape)
        inside[r0:r1, c0:c1] |= hit
    return inside


def random_map(seed: int, shape=(40, 50), p_occ=0.25, p_unknown=0.05, res=0.05, origin=(-1.3, 2.1)):
    rng = np.random.default_rng(seed)
    blobs = ndimage.binary_dilation(rng.random(shape) < p_occ * 0.2, iterations=1)
    data = np.where(blobs | (rng.random(shape) < p_occ * 0.2), 100, 0).astype(np.int8)
    data[rng.random(shape) < p_unknown] = -1
    data[18:22, 20:30] = 0  # guarantee free space
    return OccupancyMap.from_array(data, resolution=res, origin=origin, source=f"random{seed}")


@pytest.mark.parametrize("seed", range(6))
def test_cover_rectangles_exact_and_within_allowed(seed):
    rng = np.random.default_rng(seed)
    must = rng.random((37, 53)) < 0.3
    for may in (None, ndimage.binary_dilation(must, structure=np.ones((3, 3)))):
        rects = cover_rectangles(must, may)
        allowed = must if may is None else may
        cov = np.zeros_like(must)
        for r0, c0, r1, c1 in rects:
            assert r0 < r1 and c0 < c1
            assert allowed[r0:r1, c0:c1].all()
            cov[r0:r1, c0:c1] = True
        assert (cov == must).all() if may is None else (cov >= must).all()
    assert len(cover_rectangles(np.zeros((4, 4), bool))) == 0


def test_cover_merges_a_room_into_four_boxes():
    m = np.zeros((30, 40), bool)
    m[5, 5:30] = m[20, 5:30] = True
    m[5:21, 5] = m[5:21, 29] = True
    assert len(cover_rectangles(m)) == 4


def with_border(mask: np.ndarray) -> np.ndarray:
    """The map's outermost ring of cells is wall too (nothing drives off the map's edge)."""
    out = mask.copy()
    out[0, :] = out[-1, :] = out[:, 0] = out[:, -1] = True
    return out


@pytest.mark.parametrize("seed", range(4))
def test_exact_walls_cover_exactly_the_wall_cells(seed):
    occ = random_map(seed)
    for unknown in ("wall", "free"):
        model = build_world_model(occ, WorldParams(unknown=unknown, wall_tolerance=0.0), start=(0.0, 3.1, 0.0))
        inside = centres_inside_walls(model, occ)
        wall = with_border(occ.occupied_mask() | (occ.unknown_mask() if unknown == "wall" else False))
        assert (inside == wall).all()


@pytest.mark.parametrize("seed", range(4))
def test_default_tolerance_walls_cover_occupied_and_only_near_cells(seed):
    occ = random_map(seed)
    params = WorldParams()
    k = int(round(params.wall_tolerance / occ.resolution))
    assert k == 1
    model = build_world_model(occ, params)
    inside = centres_inside_walls(model, occ)
    wall = with_border(occ.occupied_mask() | occ.unknown_mask())
    near = ndimage.binary_dilation(wall, structure=np.ones((3, 3)), iterations=k)
    assert inside[wall].all()
    assert not inside[~near].any()
    # a wall box reaches at most k cells past wall cells: free cells it covers border a wall cell
    assert (inside & ~wall).sum() <= (near & ~wall).sum()


def test_wall_height_group_and_cameras():
    occ = random_map(7)
    model = build_world_model(occ, WorldParams(wall_height=0.8))
    ids = wall_geom_ids(model)
    assert len(ids) > 0
    assert np.allclose(model.geom_pos[ids, 2], 0.4) and np.allclose(model.geom_size[ids, 2], 0.4)
    assert (model.geom_group[ids] == WALL_GROUP).all()
    assert all(model.geom(int(g)).name.startswith("wall_") for g in ids)
    h = RobotHandles.from_model(model)
    assert not set(ids.tolist()) & h.robot_geoms
    cam = model.camera(OVERVIEW_CAMERA)
    assert cam.pos[2] > 1.0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "tracking") >= 0
    assert model.nlight >= 1


def test_overview_camera_sees_the_whole_map():
    occ = random_map(3, shape=(30, 90))
    params = WorldParams()
    model = build_world_model(occ, params)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = model.camera(OVERVIEW_CAMERA).id
    pos, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
    f = occ.frame
    t = np.tan(np.radians(model.cam_fovy[cam]) / 2)
    aspect = params.image_width / params.image_height
    for cx in (f.origin_x, f.origin_x + f.size_m[0]):
        for cy in (f.origin_y, f.origin_y + f.size_m[1]):
            local = rot.T @ (np.array([cx, cy, 0.0]) - pos)   # camera looks along -z
            depth = -local[2]
            assert depth > 0
            assert abs(local[1]) / depth <= t and abs(local[0]) / depth <= t * aspect


def test_start_pose_and_home_keyframe():
    occ = random_map(2)
    model = build_world_model(occ, start=(0.4, 3.0, 1.0))
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    assert h.pose(data) == pytest.approx((0.4, 3.0, 1.0))
    hx, hy, _ = home_pose(occ)
    r, c = occ.world_to_cell(hx, hy)
    assert occ.data[r, c] == 0
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert h.pose(data)[:2] == pytest.approx((hx, hy))


def test_random_world_steps_one_second_without_warnings():
    occ = random_map(5)
    model = build_world_model(occ, start=home_pose(occ))
    data = mujoco.MjData(model)
    step_random_controls(model, data)
    assert warning_count(data) == 0


def test_bad_input():
    occ = OccupancyMap.from_array(np.full((5, 5), 100, np.int8), resolution=0.05)
    with pytest.raises(MapError, match="no free cell"):
        build_world_model(occ)
    for kw in ({"wall_height": 0.0}, {"wall_height": -1.0}, {"wall_height": float("nan")},
               {"unknown": "maybe"}, {"wall_tolerance": -0.1}):
        with pytest.raises(ConfigError):
            WorldParams(**kw)
    with pytest.raises(ConfigError):
        load_world(ROOT / "worlds" / "no_such_world.xml")


def test_cli_world(tmp_path):
    occ = random_map(1)
    occ.save(tmp_path / "m.yaml")
    out = tmp_path / "sub" / "w.xml"
    cmd = [sys.executable, "-m", "gpp_sim", "world", "--map", str(tmp_path / "m.yaml"), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    model = load_world(out)
    assert len(wall_geom_ids(model)) > 0
    for extra, needle in ((["--wall-height", "0"], "wall-height"), (["--unknown", "x"], "unknown")):
        r = subprocess.run(cmd + extra, capture_output=True, text=True)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(cmd[:-1] + ["/proc/no/such/dir/w.xml"], capture_output=True, text=True)
    assert r.returncode == 2 and "cannot write" in r.stderr
    full = OccupancyMap.from_array(np.full((5, 5), 100, np.int8), resolution=0.05)
    full.save(tmp_path / "full.yaml")
    r = subprocess.run(cmd[:5] + [str(tmp_path / "full.yaml"), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "no free cell" in r.stderr


# ------------------------------------------------------------------ the project's own worlds
PROJECT_MAPS = map_yaml_files(ROOT / "maps") if (ROOT / "maps").is_dir() else []


@pytest.mark.skipif(not PROJECT_MAPS, reason="maps/ holds no map YAML yet")
@pytest.mark.parametrize("map_yaml", PROJECT_MAPS, ids=lambda p: p.stem)
def test_project_world_up_to_date_and_steps(map_yaml):
    occ = OccupancyMap.load(map_yaml)
    world = ROOT / "worlds" / f"{map_yaml.stem}.xml"
    assert world.is_file(), f"{world} missing: run scripts/make_worlds.py"
    assert world.read_text(encoding="utf-8") == world_file_text(occ, world), \
        f"{world} is stale: run scripts/make_worlds.py"
    model = load_world(world)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    step_random_controls(model, data)
    assert warning_count(data) == 0
    inside = centres_inside_walls(model, occ)
    assert inside[occ.occupied_mask()].all()


def test_hospital_wall_budget(extmaps):
    occ = OccupancyMap.load(extmaps / "ros" / "aws_hospital" / "hospital.yaml")
    model = build_world_model(occ)
    ids = wall_geom_ids(model)
    assert len(ids) <= 1500
    inside = centres_inside_walls(model, occ)
    wall = with_border(occ.occupied_mask() | occ.unknown_mask())
    assert inside[wall].all()
    assert not inside[~ndimage.binary_dilation(wall, structure=np.ones((3, 3)))].any()


def test_write_world_relative_include(tmp_path):
    occ = random_map(4)
    out = write_world(occ, tmp_path / "deep" / "x.xml")
    text = out.read_text()
    assert 'include file="' in text and not text.split('include file="')[1].startswith("/")
    assert load_world(out).ngeom > 0


def test_params_from_mapping():
    p = WorldParams.from_mapping({"wall_height": 0.7, "unknown": "free", "inflation_radius": 0.55})
    assert p.wall_height == 0.7 and p.unknown == "free" and p.wall_tolerance == WorldParams.wall_tolerance
    with pytest.raises(ConfigError, match="wall_height"):
        WorldParams.from_mapping({"wall_height": "high"})
    with pytest.raises(ConfigError):
        WorldParams.from_mapping({"wall_height": -2})
