"""``gymnasium.make_vec("gpp_sim/Nav-v0", num_envs=N)``: N episodes of one scenario in one process.

Each episode has a MuJoCo model of its own (:meth:`gpp_sim.sim.SimWorld.replica`: the cost
map, the walls and the compiled world are built once and shared), so the robots neither see
nor touch each other. Autoreset follows Gymnasium's default (next step): the step after an
episode ended resets it, ignores its action and returns its first observation with reward 0.

A step runs in three phases over all N episodes: each episode's decision (action, wheels,
collision pool), the physics, then each episode's sensing and observation, written into the
batch's arrays (nothing stacked per step). The episodes that ended are reset in between.

The physics of the episodes whose period steps in one call (nothing within reach: nearly
every period) runs in compiled loops without the GIL
(:class:`~gpp_sim.envs.physics_batch.PhysicsBatch`) on ``physics_threads`` threads (default:
one per two episodes, at most the CPUs this process may use: affinity and cgroup quota),
while this thread steps the rest one at a time with their contacts checked after each step,
as in ``gpp-sim run``, and senses each episode as soon as its physics is done. Every
episode's trajectory is the same whatever the number of threads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from .nav import NavEnv
from .physics_batch import PhysicsBatch, usable_cpus


#: episodes per physics thread below which another thread costs more than it saves (measured on
#: a 2-core VM against one thread: 2 episodes on 2 threads no faster, for 1.4 x the CPU time;
#: 4 episodes 1.2 x faster, 16 episodes 1.5 x)
EPISODES_PER_THREAD = 2


def default_threads(num_envs: int) -> int:
    """``physics_threads`` unless given: one per :data:`EPISODES_PER_THREAD` episodes, at most
    the CPUs this process may use, at least one."""
    return max(1, min(usable_cpus(), num_envs // EPISODES_PER_THREAD))


class NavVectorEnv(VectorEnv):
    """N :class:`~gpp_sim.envs.nav.NavEnv` episodes stepped together (same keyword arguments)."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, physics_threads: int | None = None, **kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self._physics = PhysicsBatch(threads=default_threads(num_envs) if physics_threads is None
                                     else physics_threads)
        kwargs.pop("vectorization_mode", None)
        first = NavEnv(**kwargs)
        kwargs.pop("world", None)
        self.envs = [first] + [NavEnv(**kwargs, world=first.setup.world.replica()) for _ in range(num_envs - 1)]
        self.num_envs = num_envs
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._obs = create_empty_array(self.single_observation_space, n=num_envs, fn=np.zeros)
        self._ended = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} environments")
        self._ended[:] = False
        obs, infos = [], {}
        for i, env in enumerate(self.envs):
            o, info = env.reset(seed=seeds[i], options=options)
            obs.append(o)
            infos = self._add_info(infos, info, i)
        self._obs = concatenate(self.single_observation_space, obs, self._obs)
        return self._obs, infos

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        if len(bad):
            i = int(bad[0])
            raise ValueError(f"action {a[i].tolist()} of episode {i} is not finite (NaN or inf)")
        n = self.num_envs
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        status = np.full(n, None, dtype=object)
        sim_time, remaining = np.zeros(n), np.zeros(n)
        results = {}
        envs, ended = self.envs, self._ended
        acts = a.tolist()                  # checked above: finite, one (v, w) per episode
        done = [True if ended[i] else env._drive(*acts[i]) for i, env in enumerate(envs)]
        stepping = [i for i in range(n) if not done[i]]
        batch, alone = [], []
        left = {}       # episode index -> (its place in the batch, the episode): step count and contacts due
        for i in stepping:
            ep = envs[i].episode
            if ep.one_call():
                left[i] = (len(batch), ep)
                batch.append(ep)
            else:
                alone.append(ep)
        # one scenario and parameters: every episode's period is the same n_sub steps
        pending = self._physics.start([ep.world.model for ep in batch], [ep.data for ep in batch],
                                      batch[0].n_sub if batch else 0)
        try:    # while the workers step the batch: the episodes stepped alone, the resets, then the
            for ep in alone:        # sensing of each episode as soon as its physics is done
                ep.physics()
            for i in range(n):
                if ended[i]:
                    o, _ = envs[i].reset()
                    for k, x in o.items():
                        self._obs[k][i] = x
            for i, env in enumerate(envs):
                if ended[i]:
                    ended[i] = False
                else:
                    if i in left:
                        k, ep = left.pop(i)
                        pending.wait(k)
                        ep.stepped_one_call()
                    if not done[i]:
                        done[i] = env.episode.end_step()
                    _, rewards[i], terminated[i], truncated[i], _ = env._end_step(done[i], self._obs, i, info=False)
                    ended[i] = terminated[i] or truncated[i]
                status[i], sim_time[i], remaining[i], result = env._info_values()
                if result is not None:
                    results[i] = result
        finally:
            pending.finish()
            for _, ep in left.values():     # an exception above: their physics ran, so does its bookkeeping
                ep.stepped_one_call()
        every = np.ones(n, dtype=bool)   # Gymnasium's vector info: an array per key and its "_key" mask
        infos = {"status": status, "_status": every, "sim_time_s": sim_time, "_sim_time_s": every,
                 "remaining_m": remaining, "_remaining_m": every}
        if results:
            res = np.full(n, None, dtype=object)
            for i, r in results.items():
                res[i] = r
            infos.update(result=res, _result=np.isin(np.arange(n), list(results)))
        return self._obs, rewards, terminated, truncated, infos

    def expert_actions(self) -> np.ndarray:
        """Each running episode's navigator command (zeros for one that resets next step)."""
        return np.stack([np.zeros(2, np.float32) if self._ended[i] else env.expert_action()
                         for i, env in enumerate(self.envs)])

    def render(self):
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        self._physics.close()
        for env in self.envs:
            env.close()
