"""Helpers shared by the MuJoCo model and world tests (menagerie-style checks)."""

from __future__ import annotations

import mujoco
import numpy as np


def warning_count(data) -> int:
    """Total of MuJoCo's warning counters (any instability, contact overflow, bad ctrl, ...)."""
    return int(sum(w.number for w in data.warning))


def step_random_controls(model, data, *, seconds: float = 1.0, seed: int = 0) -> None:
    """Step ``seconds`` with uniformly random controls inside every actuator's ctrlrange."""
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(int(seconds / model.opt.timestep)):
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)


class ConstantController:
    """A stand-in controller that ignores the plan and drives a fixed (v, w)."""

    def __init__(self, v, w):
        self.cmd = (v, w)
        self.cross_track_error = 0.0
        self.carrot = None
        self.remaining_m = 1.0
        self.mode = "track"
        self.goal_reached = False
        self.params = type("P", (), {"desired_linear_vel": 0.22})()

    def reset(self, poses, costmap=None):
        pass

    def command(self, pose, velocity, t):
        return self.cmd

    def notify_goal_reached(self):
        self.goal_reached = True
