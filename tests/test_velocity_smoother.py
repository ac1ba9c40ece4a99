"""The velocity smoother: the cases of Nav2's nav2_velocity_smoother/test/test_velocity_smoother.cpp
(findEtaConstraint / applyConstraints numbers, the step sequences, the open- and closed-loop timer
runs with simulated time, invalid parameters) and its formulas on hand-made cases."""

from __future__ import annotations

import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.nav.velocity_smoother import (VelocitySmoother, VelocitySmootherParams, apply_constraints,
                                       find_eta_constraint)

F = 20.0          # Nav2's default smoothing_frequency
ACCEL, DECEL = 0.1, -1.0


def test_nav2_find_eta_constraint():
    eta = lambda c, t: find_eta_constraint(c, t, ACCEL, DECEL, F)      # noqa: E731
    for cur, cmd in [(1.0, 1.0), (-1.0, -1.0), (0.5, 0.504), (0.5, 0.46), (0.0, 0.004), (0.04, 0.0),
                     (-0.5, -0.504), (-0.5, -0.46), (0.0, -0.004), (-0.04, 0.0), (-0.02, 0.02), (0.02, -0.02)]:
        assert eta(cur, cmd) == -1, (cur, cmd)
    for cur, cmd, expected in [(0.5, 1.5, 0.005), (1.5, 0.5, 0.05), (0.0, 1.0, 0.005), (1.0, 0.0, 0.05),
                               (-0.5, -1.5, 0.005), (-1.5, -0.5, 0.05), (0.0, -1.0, 0.005), (-1.0, 0.0, 0.05),
                               (-0.2, 0.8, 0.05), (0.2, -0.8, 0.05)]:
        assert eta(cur, cmd) == expected, (cur, cmd)


def test_nav2_apply_constraints():
    ap = lambda c, t, a, d, e: apply_constraints(c, t, a, d, e, F)     # noqa: E731
    assert ap(1.0, 1.0, 1.5, -2.0, 1.0) == 1.0
    assert ap(0.5, 0.55, 1.5, -2.0, 1.0) == 0.55
    assert ap(0.5, 0.45, 1.5, -2.0, 1.0) == 0.45
    assert ap(1.0, 2.0, 1.5, -2.0, 1.0) == pytest.approx(1.075, abs=0.01)
    assert ap(1.0, 2.0, 1.5, -2.0, 0.075) == pytest.approx(1.075, abs=0.01)
    assert ap(0.5, 0.55, 1.5, -2.0, 0.075) == pytest.approx(0.503, abs=0.01)
    assert ap(0.8, 1.0, 3.2, -3.2, 0.75) == pytest.approx(1.075, abs=0.95)


@pytest.mark.parametrize("init, target", [(1.0, 2.0), (0.0, 2.0), (-1.0, -2.0), (0.0, -2.0),
                                          (2.0, 1.0), (2.0, 0.0), (-2.0, -1.0), (-2.0, 0.0)])
def test_nav2_step_sequences_same_sign(init, target):
    """testapplyConstraints{PositiveToPositive,ZeroToPositive,...}: constant steps of accel / f away from
    zero, decel / f towards it, then the target holds."""
    speeding_up = abs(target) >= abs(init)
    dv = (ACCEL if speeding_up else -DECEL) / F
    sign = 1.0 if target > init else -1.0
    steps = int(abs(target - init) / dv)
    v = init
    for i in range(1, steps + 1):
        v = apply_constraints(v, target, ACCEL, DECEL, 1.0, F)
        assert v == pytest.approx(init + sign * i * dv, abs=0.001)
    assert v == pytest.approx(target, abs=0.001)
    assert apply_constraints(v, target, ACCEL, DECEL, 1.0, F) == pytest.approx(target, abs=0.001)


@pytest.mark.parametrize("init, target", [(-1.0, 2.0), (1.0, -2.0)])
def test_nav2_step_sequences_through_zero(init, target):
    dv_accel, dv_decel = ACCEL / F, -DECEL / F
    s = 1.0 if target > 0 else -1.0
    before, after = int(abs(init) / dv_decel), int(abs(target) / dv_accel)
    v = init
    for i in range(1, before + after + 1):
        v = apply_constraints(v, target, ACCEL, DECEL, 1.0, F)
        if s * v > 0:
            assert v == pytest.approx(s * (i - before) * dv_accel, abs=0.001)
        else:
            assert v == pytest.approx(init + s * i * dv_decel, abs=0.001)
    assert v == pytest.approx(target, abs=0.001)


def run_timer(smoother, cmd, seconds=1.5, closed_loop=False):
    """A command sent once at t = 0, then the timer for ``seconds``; closed loop feeds each output back."""
    smoother.command(cmd, 0.0)
    out, t = [], 0.0
    while t < seconds:
        measured = (out[-1], 0.0) if closed_loop and out else ((0.0, 0.0) if closed_loop else None)
        if measured is not None:
            smoother.odometry(measured, t)
        got = smoother.tick(t)
        if got is not None:
            out.append(got[0])
        t += smoother.period
    return out


def test_nav2_open_loop_timer():
    s = VelocitySmoother(VelocitySmootherParams(scale_velocities=True, deadband_velocity=(0.2, 0.0, 0.0)))
    vx = run_timer(s, (1.0, 0.0, 0.0))
    assert 19 < len(vx) < 30
    assert vx[-1] == 0.0                                  # the command timed out: brought to a stop
    first = next(v for v in vx if v != 0.0)
    assert first > 0.2                                    # the deadband holds the first small outputs
    assert max(vx) <= 0.5 and max(vx) == 0.5              # clamped to max_velocity
    nonzero = [i for i, v in enumerate(vx) if v != 0.0]
    assert vx[nonzero[0]] == pytest.approx(0.25)          # 0.125 per tick: two ticks under the deadband


def test_nav2_approx_closed_loop_timer():
    s = VelocitySmoother(VelocitySmootherParams(feedback="CLOSED_LOOP"))
    vx = run_timer(s, (1.0, 0.0, 0.0), closed_loop=True)
    assert 19 < len(vx) < 30 and vx[-1] == 0.0
    assert all(b - a < 0.126 for a, b in zip(vx, vx[1:]))  # 2.5 / 20 per tick
    assert max(vx) <= 0.5


def test_nav2_invalid_params():
    for bad in ({"max_velocity": (0.0, 0.0)}, {"feedback": "LAWLS"},
                {"max_velocity": (-10.0,) * 3, "min_velocity": (10.0,) * 3},
                {"max_accel": (-10.0,) * 3}, {"max_decel": (10.0,) * 3}):
        with pytest.raises(ConfigError):
            VelocitySmootherParams.from_mapping(bad, source="velocity_smoother")
    p = VelocitySmootherParams.from_mapping({"smoothing_frequency": 100.0, "feedback": "CLOSED_LOOP",
                                             "max_velocity": [10.0, 10.0, 10.0], "min_velocity": [0, 0, 0],
                                             "max_accel": [10, 10, 10], "max_decel": [0, 0, 0],
                                             "odom_duration": 2.0, "velocity_timeout": 4.0})
    assert p.max_velocity == (10.0, 10.0, 10.0) and p.odom_duration == 2.0


def test_scale_velocities_keeps_the_direction():
    # vx is clamped to 0.5 and may change by 2.5 / 20 = 0.125 of that: eta 0.25 scales wz's 0.4 to 0.1
    s = VelocitySmoother(VelocitySmootherParams(scale_velocities=True))
    s.command((1.0, 0.0, 0.4), 0.0)
    vx, _, wz = s.tick(0.0)
    assert vx == pytest.approx(0.125) and wz == pytest.approx(0.1)
    plain = VelocitySmoother()
    plain.command((1.0, 0.0, 0.4), 0.0)
    assert plain.tick(0.0)[2] == pytest.approx(0.16)      # unscaled: wz limited by 3.2 / 20 alone


def test_update_runs_the_ticks_due_and_holds_between():
    s = VelocitySmoother(VelocitySmootherParams(smoothing_frequency=10.0))
    s.command((0.3, 0.0), 0.0)                            # (vx, wz) for a differential drive
    assert s.update(0.0)[0] == pytest.approx(0.25)        # 2.5 / 10
    assert s.update(0.05)[0] == pytest.approx(0.25)       # no tick due: held
    assert s.update(0.1)[0] == pytest.approx(0.3)
    s.command((float("nan"), 0.0), 0.1)                   # ignored, as Nav2 ignores invalid twists
    assert s.update(0.2)[0] == pytest.approx(0.3)
