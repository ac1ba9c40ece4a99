"""Seeded closed-loop runs of Nav2's own files (Humble's: DWB; main's: MPPI, with its collision
monitor and MPPI's noise worker thread) are bit-identical: same trajectory, same events, same
in the same world and in a world built afresh; another run seed gives another run."""

import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_perception import _room  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FILES = {"dwb": ROOT / ".." / "shared" / "extmaps" / "nav2_params" / "nav2_params_humble.yaml",
         "mppi": ROOT / ".." / "shared" / "anchors" / "nav2" / "nav2_bringup" / "params" / "nav2_params.yaml"}


def _run(name: str, seed: int, world=None):
    from gpp_sim.nav.nav2_params import load_config
    from gpp_sim.sim import SimWorld, run
    from gpp_sim.world.obstacles import Obstacle

    path = FILES[name]
    if not path.is_file():
        pytest.skip(f"{path} is absent (it lives beside the repository under ../shared)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        config = load_config(path, overrides={"planner": "gpp", "perception": True, "seed": seed})
    if world is None:
        world = SimWorld(_room(5.0, 3.0), costmap_params=config.global_costmap, world_params=config.world,
                         physics_timestep=config.sim.physics_timestep,
                         pool_params=config.pool).with_scene([Obstacle("box", (2.5, 1.6), size=(0.3, 0.3))])
    r = run(world, (0.6, 1.5, 0.0), (4.2, 1.5, 0.0), params=dataclasses.replace(config.sim, max_time=6.0),
            planner_params=config.closed_loop_planner_params(), controller_params=config.controller.params)
    assert r.controller == name
    return r, world


@pytest.mark.parametrize("name", ["dwb", "mppi"])
def test_seeded_closed_loop_runs_are_bit_identical(name):
    a, world = _run(name, 3)
    b, _ = _run(name, 3, world)          # the same world again
    c, _ = _run(name, 3)                 # a world built afresh
    assert a.physics_steps > 1000 and a.travelled_m > 0.5      # under way round the box, not standing
    for r in (b, c):
        assert r.status == a.status and r.physics_steps == a.physics_steps
        assert np.array_equal(r.trajectory, a.trajectory)
        assert r.events == a.events and r.replans == a.replans
        assert np.array_equal(r.cross_track, a.cross_track)
    if name == "mppi":                   # the run's seed (the lidar's noise) moves it
        d, _ = _run(name, 4, world)
        n = min(len(d.trajectory), len(a.trajectory))
        assert not np.array_equal(d.trajectory[:n], a.trajectory[:n])
