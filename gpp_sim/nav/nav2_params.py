"""Former home of the Nav2 parameter reader; the one reader is :mod:`gpp_sim.nav.param_tree`.

Kept so that ``from gpp_sim.nav.nav2_params import load_config`` keeps working."""

from __future__ import annotations

from .param_tree import ControllerConfig, GoalCheckerParams, PlannerConfig, ProgressCheckerParams, SimConfig, config_from_mapping, did_you_mean, flat_values, load_config

__all__ = ["ControllerConfig", "GoalCheckerParams", "PlannerConfig", "ProgressCheckerParams", "SimConfig",
           "config_from_mapping", "did_you_mean", "flat_values", "load_config"]
