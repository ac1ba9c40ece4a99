"""Cost map values against a brute-force costmap_2d reference, cell for cell."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.map.costmap import (INSCRIBED, LETHAL, NO_INFORMATION, TB3_BURGER_FOOTPRINT, Costmap, CostmapParams,
                             InflationKernel, inflate, static_layer)
from gpp_sim.errors import ConfigError
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap


def brute_force_costmap(data: np.ndarray, res: float, p: CostmapParams) -> np.ndarray:
    """Reference: for every cell, the exact distance to every lethal cell within reach,
    then the costmap_2d formula and the unknown-cell rule, written independently."""
    h, w = data.shape
    lethal = data >= p.lethal_cost_threshold
    unknown = data < 0
    radius = max(p.inflation_radius, p.inscribed_radius)
    reach = int(math.floor(radius / res + 1e-9))
    best = np.full((h, w), np.inf)
    ys, xs = np.nonzero(lethal)
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            d = math.hypot(dx, dy)
            if d * res > radius + 1e-9:
                continue
            ty, tx = ys + dy, xs + dx
            ok = (ty >= 0) & (ty < h) & (tx >= 0) & (tx < w)
            np.minimum.at(best, (ty[ok], tx[ok]), d)
    out = np.zeros((h, w), np.int64)
    out[unknown] = NO_INFORMATION if p.track_unknown_space else 0
    out[lethal] = LETHAL
    ins = p.inscribed_radius
    for r, c in zip(*np.nonzero(np.isfinite(best) & ~lethal)):
        dm = best[r, c] * res
        if dm <= ins + 1e-9:
            cost = INSCRIBED
        else:
            cost = int(math.floor(252 * math.exp(-p.cost_scaling_factor * (dm - ins))))
        if out[r, c] == NO_INFORMATION:
            if (cost > 0) if p.inflate_unknown else (cost >= INSCRIBED):
                out[r, c] = cost
        else:
            out[r, c] = max(out[r, c], cost)
    return out.astype(np.uint8)


PARAMS = [
    CostmapParams(),
    CostmapParams(robot_radius=0.22, inflation_radius=0.4, cost_scaling_factor=3.0),
    CostmapParams(inflate_unknown=True),
    CostmapParams(track_unknown_space=False, inflation_radius=0.3),
    CostmapParams(footprint=TB3_BURGER_FOOTPRINT, inflation_radius=0.5),
    CostmapParams(robot_radius=0.0, inflation_radius=0.0),
]


@pytest.mark.parametrize("params", PARAMS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_maps_match_brute_force(params, seed):
    rng = np.random.default_rng(seed)
    data = rng.choice(np.array([0, 0, 0, 0, 0, 0, 0, 100, -1], np.int8), size=(37, 53))
    data[rng.random(data.shape) < 0.02] = 100
    cm = Costmap.from_occupancy(data, params, frame=GridFrame(53, 37, 0.05))
    np.testing.assert_array_equal(cm.cost, brute_force_costmap(data, 0.05, params))


@pytest.mark.parametrize("name", ["aws_hospital/hospital.yaml", "willow_2010/willow-2010-02-18-0.10.yaml",
                                  "aws_small_house/map.yaml"])
def test_real_maps_match_brute_force(extmaps, name):
    occ = OccupancyMap.load(extmaps / "ros" / name)
    params = CostmapParams()
    cm = Costmap.from_occupancy(occ, params)
    ref = brute_force_costmap(occ.data, occ.resolution, params)
    np.testing.assert_array_equal(cm.cost, ref)
    assert cm.cost.dtype == np.uint8 and cm.frame == occ.frame


def test_known_values_on_a_single_obstacle():
    data = np.zeros((41, 41), np.int8)
    data[20, 20] = 100
    p = CostmapParams(robot_radius=0.105, inflation_radius=0.55, cost_scaling_factor=10.0)
    c = Costmap.from_occupancy(data, p, frame=GridFrame(41, 41, 0.05)).cost
    assert c[20, 20] == LETHAL
    assert c[20, 22] == INSCRIBED                       # 0.10 m <= 0.105
    assert c[20, 23] == math.floor(252 * math.exp(-10 * (0.15 - 0.105)))  # 160
    assert c[20, 31] == math.floor(252 * math.exp(-10 * (0.55 - 0.105)))  # 2 at exactly 0.55 m
    assert c[20, 32] == 0                               # 0.60 m: beyond the radius
    assert c[20, 23] == 160 and c[20, 31] == 2


def test_circumscribed_cost_is_the_cost_at_the_circumscribed_radius():
    p = CostmapParams(footprint=TB3_BURGER_FOOTPRINT)
    assert p.inscribed_radius == pytest.approx(0.041)
    assert p.circumscribed_radius == pytest.approx(math.hypot(0.105, 0.105))
    cm = Costmap(np.zeros((2, 2), np.uint8), GridFrame(2, 2, 0.05), p)
    assert cm.circumscribed_cost == math.floor(252 * math.exp(-10 * (math.hypot(0.105, 0.105) - 0.041)))
    assert Costmap(np.zeros((2, 2), np.uint8), GridFrame(2, 2, 0.05)).circumscribed_cost == INSCRIBED


def test_static_layer_values():
    data = np.array([[-1, 0, 50, 99, 100]], np.int8)
    assert static_layer(data).tolist() == [[255, 0, 0, 0, 254]]
    # raw-mode bytes 101..254 arrive as negative int8; costmap_2d reads them unsigned: lethal
    raw = np.array([[101, 200, 254, 255]], np.uint8).view(np.int8)
    assert static_layer(raw).tolist() == [[254, 254, 254, 255]]
    assert static_layer(data, CostmapParams(track_unknown_space=False)).tolist() == [[0, 0, 0, 0, 254]]
    assert static_layer(data, CostmapParams(lethal_cost_threshold=50)).tolist() == [[255, 0, 254, 254, 254]]


@pytest.mark.parametrize("kwargs,field", [({"robot_radius": -1}, "robot_radius"),
                                          ({"inflation_radius": float("nan")}, "inflation_radius"),
                                          ({"cost_scaling_factor": -2}, "cost_scaling_factor"),
                                          ({"footprint": [[0, 0]]}, "footprint")])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        CostmapParams(**kwargs)


def test_from_mapping_reads_nav2_names_and_rejects_bad_types():
    p = CostmapParams.from_mapping({"inflation_radius": 0.3, "cost_scaling_factor": 4, "inflate_unknown": True,
                                    "desired_linear_vel": 0.5})
    assert (p.inflation_radius, p.cost_scaling_factor, p.inflate_unknown) == (0.3, 4.0, True)
    assert isinstance(p.cost_scaling_factor, float)
    with pytest.raises(ConfigError, match="inflate_unknown"):
        CostmapParams.from_mapping({"inflate_unknown": "yes"}, source="p.yaml")
    # a quoted number is a string, as ROS reads a parameter file (one reader for every part)
    with pytest.raises(ConfigError, match=r"p.yaml: cost_scaling_factor: expected a number, got a string \('4'\)"):
        CostmapParams.from_mapping({"cost_scaling_factor": "4"}, source="p.yaml")


@pytest.mark.parametrize("solid", [False, True])
@pytest.mark.parametrize("params", [CostmapParams(), CostmapParams(robot_radius=0.22, inflation_radius=0.8,
                                                                   cost_scaling_factor=3.0),
                                    CostmapParams(inflate_unknown=True, inflation_radius=0.3)])
def test_stamped_inflation_equals_the_distance_transform(params, solid):
    """The kernel-stamping path (few lethal cells: scan marks, windows), the lower-envelope
    distance transform (many) and scipy's EDT agree cell for cell, unknown cells included."""
    from dataclasses import replace

    rng = np.random.default_rng(7)
    p = replace(params, solid_cells=solid)
    for density in (0.002, 0.02, 0.2):
        static = np.zeros((70, 90), np.uint8)
        static[rng.random(static.shape) < density] = LETHAL
        static[rng.random(static.shape) < 0.05] = NO_INFORMATION
        a = inflate(static, 0.05, p, method="stamp")
        b = inflate(static, 0.05, p, method="edt")
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(inflate(static, 0.05, p, method="envelope"), b)
        np.testing.assert_array_equal(InflationKernel(0.05, p).inflate(static), b)


def test_envelope_inflation_equals_the_edt_on_random_grids():
    """Shapes down to one row or column, empty and full rows, radii from none to beyond the map,
    every resolution: the separable transform and the stamp are exact wherever scipy's EDT is."""
    rng = np.random.default_rng(11)
    for _ in range(120):
        h, w = (int(v) for v in rng.integers(1, 48, 2))
        static = np.zeros((h, w), np.uint8)
        static[rng.random((h, w)) < rng.choice([0.0005, 0.01, 0.1, 0.6, 0.95])] = LETHAL
        static[rng.random((h, w)) < 0.05] = NO_INFORMATION
        p = CostmapParams(robot_radius=float(rng.uniform(0, 0.3)), inflation_radius=float(rng.uniform(0, 3.0)),
                          cost_scaling_factor=float(rng.uniform(0, 12)), solid_cells=bool(rng.integers(2)),
                          inflate_unknown=bool(rng.integers(2)))
        res = float(rng.choice([0.025, 0.05, 0.1, 0.3]))
        edt = inflate(static, res, p, method="edt")
        np.testing.assert_array_equal(inflate(static, res, p, method="envelope"), edt)
        # the stamp too: kernels wider than the grid, spans of 32 bytes and more, cells at every border
        np.testing.assert_array_equal(inflate(static, res, p, method="stamp"), edt)
        # and a prepared kernel's own inflate (without solid cells one compiled call choosing the stamp or the envelope)
        np.testing.assert_array_equal(InflationKernel(res, p).inflate(static), edt)


def test_real_maps_inflate_alike_by_every_method(extmaps):
    """The ROS maps (the hospital and warehouse take the envelope under ``auto``) give the same
    cost map by the envelope, the stamp and scipy's EDT."""
    for rel in ("ros/aws_hospital/hospital.yaml", "ros/nav2_warehouse/warehouse.yaml"):
        occ = OccupancyMap.load(extmaps / rel)
        static = static_layer(occ.data, CostmapParams())
        env = inflate(static, occ.resolution, CostmapParams(), method="envelope")
        np.testing.assert_array_equal(env, inflate(static, occ.resolution, CostmapParams(), method="edt"))
        np.testing.assert_array_equal(env, inflate(static, occ.resolution, CostmapParams(), method="stamp"))


def test_stamp_clips_listed_cells_off_the_grid_as_a_brute_force_maximum():
    """``_stamp`` of cells anywhere (off every border too) equals the kernel's maximum placed at
    each listed cell and clipped to the grid, cell for cell."""
    from gpp_sim.map.costmap import _stamp

    rng = np.random.default_rng(8)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        k = int(rng.integers(0, 20))
        kernel = rng.integers(0, 254, (2 * k + 1, 2 * k + 1)).astype(np.uint8)
        rows = rng.integers(-k - 3, h + k + 3, 12).astype(np.int64)
        cols = rng.integers(-k - 3, w + k + 3, 12).astype(np.int64)
        want = np.zeros((h, w), np.uint8)
        for r, c in zip(rows, cols):
            for i in range(2 * k + 1):
                for j in range(2 * k + 1):
                    if 0 <= r - k + i < h and 0 <= c - k + j < w:
                        want[r - k + i, c - k + j] = max(want[r - k + i, c - k + j], kernel[i, j])
        got = _stamp(np.zeros((h, w), np.uint8), rows, cols, kernel, np.zeros((1, 1), np.bool_))
        np.testing.assert_array_equal(got, want)
