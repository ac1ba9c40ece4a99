"""The controller server's failure_tolerance clock and velocity thresholds, as controller_server.cpp
computeAndPublishVelocity / getThresholdedTwist define them, on hand-made timelines."""

from __future__ import annotations

import pytest

from gpp_sim.nav.controller_server import ControllerPatience, ControllerServerParams, thresholded_twist
from gpp_sim.errors import ConfigError


def test_patience_counts_from_the_last_valid_command():
    p = ControllerPatience(0.3)
    p.start(0.0)
    p.valid(1.0)
    assert not p.exceeded(1.05) and not p.exceeded(1.25)       # within 0.3 s of the last valid command
    assert p.exceeded(1.35)                                    # 0.35 s > 0.3: FollowPath fails
    assert not p.exceeded(2.0)                                 # the clock restarted with the failure
    p.valid(2.1)
    assert not p.exceeded(2.4) and p.exceeded(2.45)


def test_patience_zero_and_minus_one():
    zero = ControllerPatience(0.0)
    zero.start(0.0)
    assert zero.exceeded(0.05)                                 # no patience: the first invalid command fails
    forever = ControllerPatience(-1.0)
    forever.start(0.0)
    assert not forever.exceeded(1e6)


def test_params_and_thresholds():
    p = ControllerServerParams()
    assert (p.controller_frequency, p.failure_tolerance, p.min_x_velocity_threshold) == (20.0, 0.0, 0.0001)
    with pytest.raises(ConfigError, match="failure_tolerance"):
        ControllerServerParams(failure_tolerance=-0.5)
    ControllerServerParams(failure_tolerance=-1.0)
    t = ControllerServerParams(min_x_velocity_threshold=0.001, min_theta_velocity_threshold=0.01)
    assert thresholded_twist((0.001, 0.0101), t) == (0.0, 0.0101)
    assert thresholded_twist((0.0011, 0.5, -0.01), t) == (0.0011, 0.5, 0.0)
