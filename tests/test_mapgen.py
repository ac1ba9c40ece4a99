"""The project's own maps: up to date with the generator, the sizes asked for, passable doors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from gpp_sim.map.costmap import INSCRIBED, CostmapParams
from gpp_sim.map.mapgen import MAPS
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.resources import maps_dir
from gpp_sim.world.scene import WorldParams, sim_costmap


@pytest.mark.parametrize("spec", MAPS, ids=lambda s: s.name)
def test_committed_map_equals_generator_output(spec):
    committed = OccupancyMap.load(maps_dir() / f"{spec.name}.yaml")
    fresh = spec.build().to_map(spec.name)
    np.testing.assert_array_equal(committed.data, fresh.data,
                                  err_msg=f"maps/{spec.name} is stale: run python -m gpp_sim.map.mapgen maps/")
    assert committed.frame == fresh.frame


@pytest.mark.parametrize("name,size", [("hospital", (55.0, 24.0)), ("corridors_1", (60.0, 17.0)),
                                       ("corridors_2", (60.0, 17.0)), ("small", (8.0, 6.0))])
def test_sizes_and_resolution(name, size):
    occ = OccupancyMap.load(maps_dir() / f"{name}.yaml")
    assert occ.resolution == 0.05
    assert occ.frame.size_m == pytest.approx(size)


@pytest.mark.parametrize("spec", MAPS, ids=lambda s: s.name)
def test_free_space_is_one_region_for_an_inflated_burger(spec):
    """Every room is reachable: cells below INSCRIBED of the simulator's cost map form one
    4-connected region (the planners' connectivity), so every door leaves the robot
    (radius 0.105 m) a way through."""
    occ = OccupancyMap.load(maps_dir() / f"{spec.name}.yaml")
    cm = sim_costmap(occ, WorldParams(), CostmapParams())
    passable = cm.cost < INSCRIBED
    labels, n = ndimage.label(passable, structure=ndimage.generate_binary_structure(2, 1))
    sizes = np.bincount(labels.ravel())[1:]
    assert sizes.max() / passable.sum() > 0.999, f"{spec.name}: {n} separate regions"
    assert occ.fractions()["occupied"] > 0.02
