"""Batched episodes: wall time per episode-step of ``gpp_sim/Nav-v0`` against bare mj_step.

    python scripts/bench_vec_env.py [--scenario ID] [--sizes 1,4,16] [--steps 200] [--rounds 3]
                                    [--perception on|off]

For each N the vector environment (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)
steps random actions; its wall time per step divided by N is the cost of one episode-step
(one control period of one robot, observations and checkers included). The baseline, timed in
the same process right before, is bare ``mj_step`` of the same robot world for one control
period (the robot spinning in place, the collision pool refilled each period as the loop does).
Target (issue 25): N = 16 at <= 2x the baseline. CPU time per episode-step over the baseline's
is printed beside the wall time (less moved by other load on a shared machine).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import gymnasium as gym

import gpp_sim  # noqa: F401  (registers the environment)


def bare_period(world, start, n_sub: int, periods: int = 400) -> float:
    """Seconds of bare mj_step per control period (pool refilled each period)."""
    import mujoco

    data = mujoco.MjData(world.model)
    world.handles.set_pose(world.model, data, *start)
    world.handles.set_wheel_speeds(data, *world.drive.wheel_speeds(0.0, 1.5))
    if world.pool is not None:
        world.prepare_pool(n_sub * world.model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(periods):
        if world.pool is not None:
            world.pool.update(data)
        mujoco.mj_step(world.model, data, n_sub)
    return (time.perf_counter() - t0) / periods


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="small-across-the-door")
    ap.add_argument("--sizes", default="1,4,16")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--perception", choices=("on", "off"), default="on")
    args = ap.parse_args()
    params = {"perception": args.perception == "on"}
    sizes = [int(x) for x in args.sizes.split(",")]
    envs = {n: gym.make_vec("gpp_sim/Nav-v0", num_envs=n, scenario=args.scenario, params=params,
                            vectorization_mode="vector_entry_point") for n in sizes}
    first = next(iter(envs.values())).envs[0]
    world, start = first.setup.world, first.scenario.start
    n_sub = first.setup.episode().n_sub
    rng = np.random.default_rng(0)
    ratios = {k: [] for k in envs}
    cpu_ratios = {k: [] for k in envs}
    for _ in range(args.rounds):
        for n, v in envs.items():
            c0 = time.process_time()
            base = bare_period(world, start, n_sub)
            base_cpu = (time.process_time() - c0) / 400
            v.reset(seed=1)
            acts = rng.uniform(-1, 1, (args.steps, n, 2)) * v.single_action_space.high
            c0, t0 = time.process_time(), time.perf_counter()
            for a in acts:
                v.step(a)
            per = (time.perf_counter() - t0) / (args.steps * n)
            per_cpu = (time.process_time() - c0) / (args.steps * n)
            ratios[n].append(per / base)
            cpu_ratios[n].append(per_cpu / base_cpu)
            print(f"  N={n:2d}: {per * 1e6:7.1f} us per episode-step "
                  f"(CPU {per_cpu * 1e6:7.1f}), bare period {base * 1e6:6.1f} us (CPU {base_cpu * 1e6:6.1f}), "
                  f"ratio {per / base:5.2f} (CPU {per_cpu / base_cpu:5.2f})", flush=True)
    print(f"scenario {args.scenario}, perception {args.perception}, {n_sub} physics steps per period, "
          f"{args.steps} random steps per round, {args.rounds} rounds")
    for n in sizes:
        r, c = ratios[n], cpu_ratios[n]
        print(f"N={n:2d}: episode-step / bare period median {statistics.median(r):.2f} "
              f"(min {min(r):.2f}, max {max(r):.2f}); CPU time {statistics.median(c):.2f} "
              f"(min {min(c):.2f}, max {max(c):.2f})  target <= 2 at N = 16")


if __name__ == "__main__":
    main()
