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
