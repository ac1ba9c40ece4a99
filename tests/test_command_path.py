"""The velocity smoother in the closed loop: it sits between the controller and the wheels."""

from __future__ import annotations

import numpy as np
import pytest

from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimParams, SimWorld, run
from gpp_sim.nav.velocity_smoother import VelocitySmootherParams

SCENARIO = next(s for s in load_scenarios(maps_dir() / "scenarios.yaml") if s.id == "small-across-the-door")


@pytest.fixture(scope="module")
def world():
    return SimWorld.from_map(SCENARIO.map)


def peak_speed(result) -> float:
    t, x, y = result.trajectory[:, 0], result.trajectory[:, 1], result.trajectory[:, 2]
    dt = np.diff(t)
    step = dt > 0                                          # the trajectory repeats the final pose
    return float(np.max(np.hypot(np.diff(x), np.diff(y))[step] / dt[step]))


def test_the_smoother_limits_what_reaches_the_wheels(world):
    slow = VelocitySmootherParams(max_velocity=(0.1, 0.0, 2.5), min_velocity=(-0.1, 0.0, -2.5))
    limited = run(world, SCENARIO.start, SCENARIO.goal, params=SimParams(velocity_smoother=slow))
    assert limited.status == "arrived" and limited.collisions == 0
    assert peak_speed(limited) <= 0.1 * 1.05              # the Burger's 0.22 m/s never reaches the wheels
    assert limited.sim_time_s > limited.path_length_m / 0.1
