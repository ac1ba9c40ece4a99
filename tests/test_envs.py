"""The Gymnasium environment gpp_sim/Nav-v0 and its batched form, on the project's small map."""

import math
import time

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import gpp_sim  # noqa: E402,F401  (registers gpp_sim/Nav-v0)
from gpp_sim.envs.nav import NavEnv  # noqa: E402

SCENARIO = "small-across-the-door"


@pytest.fixture(scope="module")
def base():
    """One environment whose world the others replicate (building a world is the slow part)."""
    return NavEnv(SCENARIO)


def make(base, **kw):
    return NavEnv(SCENARIO, world=base.setup.world.replica(), **kw)


def test_registered_and_passes_gymnasiums_checker(base):
    from gymnasium.utils.env_checker import check_env

    assert "gpp_sim/Nav-v0" in gym.registry
    env = make(base, observations=("scan", "goal", "velocity", "costmap", "plan"), render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


def test_the_expert_arrives_without_contact(base):
    env = make(base)
    obs, info = env.reset(seed=1)
    total, steps = 0.0, 0
    first_remaining = info["remaining_m"]
    while True:
        obs, r, term, trunc, info = env.step(env.expert_action())
        total += r
        steps += 1
        if term or trunc:
            break
    res = info["result"]
    assert term and not trunc and info["status"] == "arrived" and res["collisions"] == 0
    assert res["final_position_error_m"] <= 0.05
    # the documented reward: progress along the first plan, time, arrival
    assert total == pytest.approx(first_remaining - 0.01 * steps + 10.0, abs=1e-6)
    goal = obs["goal"]
    assert math.hypot(goal[0], goal[1]) <= 0.05


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r))
        if term or trunc:
            break
    return out


def test_seeded_episodes_are_identical(base):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 2)) * [0.22, 2.84]
    a = _rollout(make(base), 7, actions)
    b = _rollout(make(base), 7, actions)
    c = _rollout(make(base), 8, actions)
    same = lambda x, y: all(np.array_equal(x[0][k], y[0][k]) for k in x[0]) and x[1] == y[1]
    assert all(same(x, y) for x, y in zip(a[1:], b[1:]))
    assert not all(np.array_equal(x[0]["scan"], y[0]["scan"]) for x, y in zip(a[1:], c[1:]))  # noise seeded


def test_actions_are_clipped_to_the_robots_limits_and_nan_refused(base):
    env1, env2 = make(base), make(base)
    r1 = _rollout(env1, 3, [np.array([5.0, -40.0])] * 10)
    r2 = _rollout(env2, 3, [np.array([0.22, -2.84])] * 10)
    assert all(np.array_equal(x[0]["velocity"], y[0]["velocity"]) for x, y in zip(r1[1:], r2[1:]))
    with pytest.raises(ValueError, match="not finite"):
        env1.step(np.array([np.nan, 0.0]))


def test_a_ray_with_no_return_reads_range_max(base):
    env = make(base)
    obs, _ = env.reset(seed=0)
    scan = obs["scan"]
    space = env.observation_space["scan"]
    assert space.contains(scan)
    ranges = env.episode.last_scan.ranges
    assert np.isinf(ranges).any()          # the small map has open directions beyond 3.5 m
    assert (scan[np.isinf(ranges)] == env.range_max).all()


def test_collision_terminates_and_timeout_truncates(base):
    env = make(base)
    env.reset(seed=0, options={"start": (3.0, 1.0, 0.0)})   # 1 m from the dividing wall at x = 4
    total = 0.0
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([0.22, 0.0]))
        total += r
        if term or trunc:
            break
    assert term and not trunc and info["status"] == "collision" and r < -9.0
    env = make(base, params={"max_time": 1.0})
    env.reset(seed=0)
    for _ in range(100):
        _, r, term, trunc, info = env.step(np.zeros(2))
        if term or trunc:
            break
    assert trunc and not term and info["status"] == "timeout"


def test_bad_input_names_the_value(base):
    with pytest.raises(ValueError, match="no-such-scenario"):
        NavEnv("no-such-scenario")
    with pytest.raises(ValueError, match="unknown observation option 'lidar'"):
        make(base, observations=("scan", "lidar"))
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1, got 0"):
        gym.make_vec("gpp_sim/Nav-v0", num_envs=0, scenario=SCENARIO, vectorization_mode="vector_entry_point")


def test_vector_env_batches_and_autoresets_next_step(base):
    from gpp_sim.envs.vector import NavVectorEnv

    v = NavVectorEnv(3, scenario=SCENARIO, world=base.setup.world.replica(), params={"max_time": 0.5})
    obs, _ = v.reset(seed=10)
    assert obs["scan"].shape == (3, 360) and v.observation_space.contains(obs)
    single = make(base, params={"max_time": 0.5})
    o1, _ = single.reset(seed=11)
    assert np.array_equal(obs["scan"][1], o1["scan"])           # env i is seeded seed + i
    ended = None
    for k in range(40):
        obs, r, term, trunc, info = v.step(np.zeros((3, 2)))
        if (term | trunc).any():
            ended = k
            assert trunc.all() and info["status"].tolist() == ["timeout"] * 3
            break
    assert ended is not None
    obs, r, term, trunc, info = v.step(np.full((3, 2), 0.2))   # next step: reset, action ignored
    assert (r == 0).all() and not term.any() and not trunc.any()
    assert (obs["velocity"] == 0).all() and (info["sim_time_s"] == 0).all()
    with pytest.raises(ValueError, match="episode 2"):
        v.step(np.array([[0, 0], [0, 0], [np.nan, 0]]))


@pytest.mark.parametrize("threads", [1, 3])
def test_the_batch_equals_the_episodes_stepped_one_by_one(base, threads):
    """The vector env's phases (all decisions, all physics, on one thread or several, all
    sensing written into the batch's rows) give each episode exactly what a lone NavEnv gives,
    autoresets included: random actions in the open, then driving into the dividing wall (the
    periods near it stepped one step at a time, collisions within a period)."""
    from gpp_sim.envs.vector import NavVectorEnv

    keys = ("scan", "goal", "velocity", "plan")
    params = {"max_time": 2.0}
    v = NavVectorEnv(3, scenario=SCENARIO, world=base.setup.world.replica(), params=params,
                     observations=keys, physics_threads=threads)
    assert v._physics.threads == threads and v._physics._fn is not None   # the compiled loop, not the fallback
    batched, start = [], v._physics.start
    v._physics.start = lambda models, datas, n: (batched.append(len(datas)), start(models, datas, n))[1]
    singles = [make(base, params=params, observations=keys) for _ in range(3)]
    rng = np.random.default_rng(3)
    high = v.single_action_space.high
    resets, statuses = 0, []
    legs = [(20, None, 60, lambda: rng.uniform(-1, 1, (3, 2)) * high),
            (30, {"start": (3.7, 1.0, 0.0)}, 50, lambda: rng.uniform([0.5, -0.2], [1.0, 0.2], (3, 2)) * high)]
    for seed, options, steps, actions in legs:
        obs, _ = v.reset(seed=seed, options=options)
        lone = [e.reset(seed=seed + i, options=options)[0] for i, e in enumerate(singles)]
        ended = [False] * 3
        for _ in range(steps):
            a = actions()
            obs, r, term, trunc, info = v.step(a)
            statuses += [s for s in info["status"] if s]
            for i, e in enumerate(singles):
                if ended[i]:
                    (lone[i], li), ri, ti, ui = e.reset(), 0.0, False, False
                    ended[i] = False
                    resets += 1
                else:
                    lone[i], ri, ti, ui, li = e.step(a[i])
                    ended[i] = ti or ui
                assert (r[i], term[i], trunc[i]) == (ri, ti, ui)
                assert (info["status"][i], info["sim_time_s"][i], info["remaining_m"][i]) == \
                    (li["status"], li["sim_time_s"], li["remaining_m"])
                assert ("result" in li) == bool(info.get("_result", np.zeros(3, bool))[i])
                if "result" in li:      # run.json's keys, the clocks of this machine aside
                    clocks = ("wall_time_s", "real_time_factor", "planning_time_s", "planning_time_total_s")
                    assert {k: x for k, x in info["result"][i].items() if k not in clocks} == \
                        {k: x for k, x in li["result"].items() if k not in clocks}
                for k in keys:
                    assert np.array_equal(obs[k][i], lone[i][k]), k
    assert resets >= 3 and "collision" in statuses and "timeout" in statuses, statuses
    assert max(batched) == 3 and min(batched) < 3       # all three batched, and some periods alone
    v.close()


def test_physics_batch_steps_bit_for_bit_as_mj_step(base, monkeypatch):
    """The batch's compiled loop (any number of threads, more than the pairs too) and its
    fallback through the binding leave each data exactly as ``mujoco.mj_step`` does."""
    import mujoco

    from gpp_sim.envs import physics_batch
    from gpp_sim.envs.physics_batch import PhysicsBatch
    from gpp_sim.kernels import call_c2

    worlds = [base.setup.world.replica() for _ in range(5)]
    x, y, yaw = base.scenario.start

    def fresh():
        datas = []
        for k, w in enumerate(worlds):
            d = mujoco.MjData(w.model)
            w.handles.set_pose(w.model, d, x + 0.05 * k, y, yaw + 0.3 * k)
            w.handles.set_wheel_speeds(d, *w.drive.wheel_speeds(0.2 - 0.1 * k, 0.5 * k - 1.0))
            datas.append(d)
        return datas

    def state(d):
        return [d.time, d.ncon, *(a.copy() for a in (d.qpos, d.qvel, d.act, d.qacc_warmstart, d.sensordata,
                                                      d.xpos, d.geom_xpos))]

    want = fresh()
    for w, d in zip(worlds, want):
        mujoco.mj_step(w.model, d, 25)
    models = [w.model for w in worlds]
    address = physics_batch.mj_step_address()
    assert address is not None
    n = len(worlds)
    for threads in (1, 2, 7):
        got = fresh()
        batch = PhysicsBatch(threads=threads)
        pending = batch.start(models, got, 10)
        deadline = time.monotonic() + 10.0
        while not pending._state[:n].all() and time.monotonic() < deadline:
            time.sleep(0.01)            # the workers step every pair meanwhile (one thread: start did)
        assert pending._state[:n].all() and len(pending._jobs) == min(threads - 1, n - 1)
        pending.finish()
        assert all(job.done() for job in pending._jobs)
        pending = batch.start(models, got, 15)
        pending.wait(2)                 # pair 2 stepped (0 and 1 claimed before it, maybe still stepping)
        assert pending._state[2] == 1
        assert all(np.array_equal(u, v) for u, v in zip(state(got[2]), state(want[2]))), threads
        pending.finish()
        batch.close()
        for a, b in zip(got, want):
            for u, v in zip(state(a), state(b)):
                assert np.array_equal(u, v), threads
        got = fresh()
        batch.step(models, got, 25)     # start + finish
        batch.close()
        for a, b in zip(got, want):
            assert all(np.array_equal(u, v) for u, v in zip(state(a), state(b))), threads
    monkeypatch.setattr(physics_batch, "mj_step_address", lambda: None)   # a mujoco without the library file
    got = fresh()
    PhysicsBatch(threads=2).step(models, got, 25)
    for a, b in zip(got, want):
        assert all(np.array_equal(u, v) for u, v in zip(state(a), state(b)))
    # the intrinsic's Python form: one C mj_step through ctypes
    one, ref = fresh()[0], fresh()[0]
    call_c2(address, models[0]._address, one._address)
    mujoco.mj_step(models[0], ref)
    assert np.array_equal(one.qpos, ref.qpos) and one.time == ref.time
    with pytest.raises(ValueError, match="physics_threads must be an integer >= 1, got 0"):
        gym.make_vec("gpp_sim/Nav-v0", num_envs=2, scenario=SCENARIO, vectorization_mode="vector_entry_point",
                     physics_threads=0)
    for bad in (True, 1.5, "2", -1):
        with pytest.raises(ValueError, match="physics_threads must be an integer >= 1"):
            PhysicsBatch(threads=bad)
    assert PhysicsBatch(threads=np.int64(3)).threads == 3


def test_physics_batch_steps_a_data_near_its_arena_limit_through_the_binding(monkeypatch):
    """A data that has used more than a quarter of its arena goes through ``mujoco.mj_step``
    (which turns MuJoCo's out-of-memory error into ``FatalError``), the others through the
    compiled loop; both end as ``mj_step`` leaves them."""
    import mujoco

    from gpp_sim.envs.physics_batch import ARENA_SHARE, PhysicsBatch

    boxes = "".join(f'<body pos="{0.3 * i} 0 0.05"><freejoint/><geom type="box" size=".1 .1 .05"/></body>'
                    for i in range(3))
    tight = mujoco.MjModel.from_xml_string(f'<mujoco><size memory="64K"/><worldbody><geom type="plane" '
                                           f'size="5 5 .1"/>{boxes}</worldbody></mujoco>')
    roomy = mujoco.MjModel.from_xml_string(f'<mujoco><worldbody><geom type="plane" size="5 5 .1"/>{boxes}'
                                           '</worldbody></mujoco>')
    models = [tight, roomy]
    datas, want = [mujoco.MjData(m) for m in models], [mujoco.MjData(m) for m in models]
    for m, d, w in zip(models, datas, want):
        mujoco.mj_step(m, d, 3)
        mujoco.mj_step(m, w, 3)
    assert datas[0].maxuse_arena > ARENA_SHARE * tight.narena > 0
    assert datas[1].maxuse_arena < ARENA_SHARE * roomy.narena
    through = []
    step = mujoco.mj_step

    def spy(m, d, n=1):
        through.append(m)
        step(m, d, n)

    monkeypatch.setattr(mujoco, "mj_step", spy)
    PhysicsBatch(threads=2).step(models, datas, 7)
    monkeypatch.undo()
    assert through == [tight]
    for m, d, w in zip(models, datas, want):
        mujoco.mj_step(m, w, 7)
        assert d.time == w.time and np.array_equal(d.qpos, w.qpos) and np.array_equal(d.qvel, w.qvel)
    # the same through start / wait, with the binding's pair among compiled ones
    models = [roomy, tight, roomy]
    datas = [mujoco.MjData(roomy), datas[0], mujoco.MjData(roomy)]
    want = [mujoco.MjData(roomy), mujoco.MjData(tight), mujoco.MjData(roomy)]
    mujoco.mj_copyData(want[1], tight, datas[1])
    batch = PhysicsBatch(threads=3)
    pending = batch.start(models, datas, 4)
    for i in (0, 1, 2):
        pending.wait(i)
        mujoco.mj_step(models[i], want[i], 4)
        assert datas[i].time == want[i].time and np.array_equal(datas[i].qpos, want[i].qpos), i
    pending.finish()
    batch.close()


def test_physics_batch_finish_after_an_interrupt_leaves_every_pair_stepped(base):
    """The vector env calls ``finish`` in a ``finally``: after an interrupt between ``start``
    and the waits, every pair is stepped once and no worker is still running."""
    import mujoco

    from gpp_sim.envs.physics_batch import PhysicsBatch

    worlds = [base.setup.world.replica() for _ in range(8)]
    models = [w.model for w in worlds]
    datas, want = [mujoco.MjData(m) for m in models], [mujoco.MjData(m) for m in models]
    batch = PhysicsBatch(threads=3)
    with pytest.raises(KeyboardInterrupt):
        pending = batch.start(models, datas, 40)
        try:
            raise KeyboardInterrupt
        finally:
            pending.finish()
    assert pending._state[:8].all() and all(job.done() for job in pending._jobs)
    for m, d, w in zip(models, datas, want):
        mujoco.mj_step(m, w, 40)
        assert d.time == w.time and np.array_equal(d.qpos, w.qpos)
    batch.close()


def test_an_error_while_the_vector_env_senses_leaves_the_batch_stepped_and_counted(base):
    """An exception in one episode's sensing propagates from ``step`` after every batched
    episode's physics is done (the workers back) and its step count and contacts are taken."""
    from gpp_sim.envs.vector import NavVectorEnv

    v = NavVectorEnv(4, scenario=SCENARIO, world=base.setup.world.replica(), physics_threads=2)
    v.reset(seed=5)
    v.step(np.zeros((4, 2)))
    before = [(e.episode.steps, e.episode.data.time) for e in v.envs]

    def broken():
        raise RuntimeError("sensing failed")

    v.envs[1].episode.end_step = broken
    with pytest.raises(RuntimeError, match="sensing failed"):
        v.step(np.zeros((4, 2)))
    n_sub = v.envs[0].episode.n_sub
    for e, (steps, t) in zip(v.envs, before):
        assert e.episode.steps == steps + n_sub
        assert e.episode.data.time == pytest.approx(t + n_sub * e.episode.world.model.opt.timestep)
    v.close()


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs os.fork (POSIX)")
def test_physics_batch_in_a_forked_child_starts_its_own_workers(base):
    """A child forked from a process whose batch has worker threads gets none of them: its
    first step starts its own instead of waiting forever on the parent's."""
    import os

    import mujoco

    from gpp_sim.envs.physics_batch import PhysicsBatch

    worlds = [base.setup.world.replica() for _ in range(2)]
    models = [w.model for w in worlds]
    datas = [mujoco.MjData(m) for m in models]
    batch = PhysicsBatch(threads=2)
    batch.step(models, datas, 2)                 # the parent's worker exists now
    t_parent = datas[1].time
    pid = os.fork()
    if pid == 0:                                 # the child: step, exit 0 if it went through
        try:
            batch.step(models, datas, 3)
            os._exit(0 if datas[1].time > t_parent else 3)
        except BaseException:
            os._exit(4)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    else:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        pytest.fail("the forked child's step hung")
    assert os.waitstatus_to_exitcode(status) == 0
    batch.close()


def test_usable_cpus_follows_the_cgroup_quota(tmp_path):
    """The default thread count's CPU figure: the affinity mask capped by the cgroup's CPU
    quota, rounded up (v2 ``cpu.max``, v1 ``cpu.cfs_quota_us``); no quota, no cap."""
    import os

    from gpp_sim.envs.physics_batch import cgroup_cpu_quota, usable_cpus

    mask = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    v2 = tmp_path / "v2"
    (v2 / "job").mkdir(parents=True)
    (v2 / "job" / "cpu.max").write_text("150000 100000\n")
    (tmp_path / "proc_v2").write_text("0::/job\n")
    assert cgroup_cpu_quota(str(v2), str(tmp_path / "proc_v2")) == 1.5
    assert usable_cpus(cgroup_root=str(v2), proc_cgroup=str(tmp_path / "proc_v2")) == min(mask, 2)
    (v2 / "job" / "cpu.max").write_text("max 100000\n")
    assert cgroup_cpu_quota(str(v2), str(tmp_path / "proc_v2")) is None
    v1 = tmp_path / "v1"
    (v1 / "cpu,cpuacct" / "box").mkdir(parents=True)
    (v1 / "cpu,cpuacct" / "box" / "cpu.cfs_quota_us").write_text("50000\n")
    (v1 / "cpu,cpuacct" / "box" / "cpu.cfs_period_us").write_text("100000\n")
    (tmp_path / "proc_v1").write_text("9:pids:/box\n4:cpu,cpuacct:/box\n")
    assert cgroup_cpu_quota(str(v1), str(tmp_path / "proc_v1")) == 0.5
    assert usable_cpus(cgroup_root=str(v1), proc_cgroup=str(tmp_path / "proc_v1")) == 1
    (v1 / "cpu,cpuacct" / "box" / "cpu.cfs_quota_us").write_text("-1\n")
    assert cgroup_cpu_quota(str(v1), str(tmp_path / "proc_v1")) is None
    assert usable_cpus(cgroup_root=str(tmp_path / "none"), proc_cgroup=str(tmp_path / "missing")) == mask
