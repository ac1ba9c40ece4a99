"""Batched episodes: wall time per episode-step of ``gpp_sim/Nav-v0`` against bare mj_step.

    python scripts/bench_vec_env.py [--scenario ID] [--sizes 1,4,16] [--steps 200] [--rounds 3]
                                    [--perception on|off] [--threads 1,auto] [--block 10]

For each N and each ``physics_threads`` setting (``auto``: the environment's default, one
thread per two episodes, at most the CPUs this process may use) the vector environment
(``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``) steps random actions; its
wall time per step divided by N is the cost of one episode-step (one control period of one
robot, observations and checkers included). The baseline is bare ``mj_step`` of the same robot
world (a model of its own) for one control period: the robot spinning in place, the collision
pool refilled each period as the loop does. Baseline and environments run interleaved in
blocks (``--block`` steps of each environment, then as many bare periods as they held
episode-steps), so that a change of the machine's speed within a round moves both alike.
Target (issue 25): N = 16 at <= 2x the baseline. CPU time per episode-step over the baseline's
is printed beside the wall time: with more than one physics thread it exceeds the wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import gymnasium as gym

import gpp_sim  # noqa: F401  (registers the environment)


class Bare:
    """Bare mj_step of one control period in a world of its own (the robot spinning in place)."""

    def __init__(self, world, start, n_sub: int):
        import mujoco

        self.world, self.n_sub = world, n_sub
        self.data = mujoco.MjData(world.model)
        world.handles.set_pose(world.model, self.data, *start)
        world.handles.set_wheel_speeds(self.data, *world.drive.wheel_speeds(0.0, 1.5))
        if world.pool is not None:
            world.prepare_pool(n_sub * world.model.opt.timestep)

    def periods(self, k: int) -> tuple[float, float]:
        """Wall and CPU seconds of ``k`` control periods."""
        import mujoco

        m, d, pool, n = self.world.model, self.data, self.world.pool, self.n_sub
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(k):
            if pool is not None:
                pool.update(d)
            mujoco.mj_step(m, d, n)
        return time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="small-across-the-door")
    ap.add_argument("--sizes", default="1,4,16")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--perception", choices=("on", "off"), default="on")
    ap.add_argument("--threads", default="1,auto", help="physics_threads settings, comma-separated (auto: default)")
    ap.add_argument("--block", type=int, default=10, help="environment steps per interleaved block")
    args = ap.parse_args()
    params = {"perception": args.perception == "on"}
    sizes = [int(x) for x in args.sizes.split(",")]
    threads = [None if t == "auto" else int(t) for t in args.threads.split(",")]
    envs = {}
    for n in sizes:
        for t in threads:
            envs[n, t] = gym.make_vec("gpp_sim/Nav-v0", num_envs=n, scenario=args.scenario, params=params,
                                      vectorization_mode="vector_entry_point", physics_threads=t)
    first = next(iter(envs.values())).envs[0]
    n_sub = first.setup.episode().n_sub
    bare = Bare(first.setup.world.replica(), first.scenario.start, n_sub)
    rng = np.random.default_rng(0)
    ratios = {k: [] for k in envs}
    cpu_ratios = {k: [] for k in envs}
    for _ in range(args.rounds):
        for (n, t), v in envs.items():
            v.reset(seed=1)
            acts = rng.uniform(-1, 1, (args.steps, n, 2)) * v.single_action_space.high
            wall = cpu = base = base_cpu = 0.0
            for b in range(0, args.steps, args.block):
                chunk = acts[b:b + args.block]
                x, xc = bare.periods(len(chunk) * n)
                base, base_cpu = base + x, base_cpu + xc
                c0, t0 = time.process_time(), time.perf_counter()
                for a in chunk:
                    v.step(a)
                wall, cpu = wall + time.perf_counter() - t0, cpu + time.process_time() - c0
            k = args.steps * n
            ratios[n, t].append(wall / base)
            cpu_ratios[n, t].append(cpu / base_cpu)
            print(f"  N={n:2d} threads {v._physics.threads}: {wall / k * 1e6:7.1f} us per episode-step "
                  f"(CPU {cpu / k * 1e6:7.1f}), bare period {base / k * 1e6:6.1f} us (CPU {base_cpu / k * 1e6:6.1f}), "
                  f"ratio {wall / base:5.2f} (CPU {cpu / base_cpu:5.2f})", flush=True)
    print(f"scenario {args.scenario}, perception {args.perception}, {n_sub} physics steps per period, "
          f"{args.steps} random steps per round in blocks of {args.block}, {args.rounds} rounds")
    for (n, t), v in envs.items():
        r, c = ratios[n, t], cpu_ratios[n, t]
        print(f"N={n:2d} physics_threads {'auto' if t is None else t} ({v._physics.threads}): episode-step / bare "
              f"period median {statistics.median(r):.2f} (min {min(r):.2f}, max {max(r):.2f}); CPU time "
              f"{statistics.median(c):.2f} (min {min(c):.2f}, max {max(c):.2f})  target <= 2 at N = 16")
    for v in envs.values():
        v.close()


if __name__ == "__main__":
    main()
