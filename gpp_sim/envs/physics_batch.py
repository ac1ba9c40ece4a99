"""Many episodes' physics stepped one control period each, the MuJoCo calls spread over threads.

MuJoCo's Python binding releases the GIL inside ``mj_step`` but needs it back after every call,
so threads that loop over ``mujoco.mj_step`` wait on each other (and on any Python the calling
thread runs). Here each worker runs one compiled loop without the GIL that claims pairs in
order (an atomic counter), steps each with the C ``mj_step`` of the binding's own
``libmujoco`` (the copy already loaded, checked by its version) and marks it done (a release
store). The calling thread goes on with Python meanwhile (the vector environment senses each
episode as soon as its physics is done) and, when it must wait for a pair, claims and steps
unclaimed ones itself. Each episode's model and data are its own, so every episode's data
ends bit for bit as ``mujoco.mj_step(model, data, nstep)`` leaves it, whatever the number of
threads.

What the binding adds around its own calls is the conversion of MuJoCo's fatal errors into a
Python ``FatalError``; in a direct call such an error ends the process. The error MuJoCo's
documentation names for a valid model in simulation is its memory (the arena) running out,
so a data that has used more than :data:`ARENA_SHARE` of its arena is stepped through the
binding instead.
"""

from __future__ import annotations

import ctypes
import math
import operator
import os
from concurrent.futures import wait
from pathlib import Path

import numpy as np

from ..kernels import atomic_add, call_c2, load_acquire, njit, store_release


def usable_cpus(*, cgroup_root: str = "/sys/fs/cgroup", proc_cgroup: str = "/proc/self/cgroup") -> int:
    """CPUs this process may use: its affinity mask (where the OS has one), capped by its
    cgroup's CPU quota rounded up (a container given ``--cpus 2`` on a larger host)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:      # not on Linux
        n = os.cpu_count() or 1
    quota = cgroup_cpu_quota(cgroup_root, proc_cgroup)
    return max(1, min(n, math.ceil(quota))) if quota is not None else n


def cgroup_cpu_quota(root: str, proc_cgroup: str) -> float | None:
    """CPUs' worth of time the process's cgroup may use (quota / period; cgroup v2's
    ``cpu.max``, v1's ``cpu.cfs_quota_us``), or None: no quota or no cgroup files."""
    try:
        lines = Path(proc_cgroup).read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        rel = path.lstrip("/")
        try:
            if controllers == "":                          # cgroup v2
                fields = (Path(root) / rel / "cpu.max").read_text().split()
                if fields and fields[0] != "max":
                    return float(fields[0]) / float(fields[1])
            elif "cpu" in controllers.split(","):          # cgroup v1
                for folder in ("cpu", "cpu,cpuacct", "cpuacct,cpu"):
                    base = Path(root) / folder / rel
                    if (base / "cpu.cfs_quota_us").is_file():
                        quota = float((base / "cpu.cfs_quota_us").read_text())
                        if quota > 0:
                            return quota / float((base / "cpu.cfs_period_us").read_text())
                        break
        except (OSError, ValueError, IndexError, ZeroDivisionError):
            continue
    return None


def mj_step_address() -> int | None:
    """Address of ``mj_step`` in the ``libmujoco`` that the ``mujoco`` package has loaded, or
    None: the file in the package's folder must be loaded already (never a second copy) and
    report the binding's version."""
    import mujoco

    folder = Path(mujoco.__file__).resolve().parent
    mode = getattr(os, "RTLD_NOLOAD", 0) | getattr(os, "RTLD_NOW", 0)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(folder.glob(pattern)):
            try:
                lib = ctypes.CDLL(str(path), mode=mode) if mode else ctypes.CDLL(str(path))
                if lib.mj_version() == mujoco.mj_version():
                    return ctypes.cast(lib.mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


#: a data whose arena use has passed this share of its size is stepped through the binding
#: (an exhausted arena is a fatal MuJoCo error: the binding raises it, a direct call would exit)
ARENA_SHARE = 0.25


@njit(nogil=True, cache=True)
def _step_claimed(fn, models, datas, nstep, state, k):
    """Step claimed pair ``k`` ``nstep`` times and mark it done (``state[k] = 1``, a release store:
    its data is complete for whoever sees the mark)."""
    for _ in range(nstep):
        call_c2(fn, models[k], datas[k])
    store_release(state, k, 1)


@njit(nogil=True, cache=True)
def _serve(fn, models, datas, nstep, state):
    """Claim pairs in turn (``state[n]``: the next unclaimed one) and step each until none is left."""
    n = models.shape[0]
    while True:
        k = atomic_add(state, n, 1)
        if k >= n:
            return
        _step_claimed(fn, models, datas, nstep, state, k)


@njit(nogil=True, cache=True)
def _until_done(fn, models, datas, nstep, state, j):
    """Return once pair ``j`` is done, stepping unclaimed pairs meanwhile (those after ``j``
    are claimed only once ``j`` itself is claimed: claims go in order)."""
    n = models.shape[0]
    while load_acquire(state, j) == 0:
        if load_acquire(state, n) < n:
            k = atomic_add(state, n, 1)
            if k < n:
                _step_claimed(fn, models, datas, nstep, state, k)


@njit(nogil=True, cache=True)
def _until_all_done(fn, models, datas, nstep, state):
    """:func:`_until_done` for every pair, in one call (nothing interrupts it half way)."""
    for j in range(models.shape[0]):
        _until_done(fn, models, datas, nstep, state, j)


class Pending:
    """A batch's physics under way: :meth:`wait` returns once one pair is stepped (the calling
    thread steps unclaimed pairs meanwhile), :meth:`finish` once every pair is and the workers
    are back. Pairs are claimed in order, so waiting for them in order never idles a thread
    while a pair is left."""

    def __init__(self, fn, ma, da, nstep, state, slot, jobs, keep=()):
        self._args, self._state, self._slot, self._jobs = (fn, ma, da, nstep), state, slot, jobs
        self._keep = keep       # the models and datas the addresses point into, alive till finish

    def wait(self, i: int) -> None:
        """Return once pair ``i`` (its place in the lists given to :meth:`PhysicsBatch.start`) is stepped."""
        k = self._slot[i]
        if k >= 0:
            _until_done(*self._args, self._state, k)

    def finish(self) -> None:
        """Return once every pair is stepped and every worker has returned (their errors raised)."""
        try:
            if len(self._args[1]):
                _until_all_done(*self._args, self._state)
        finally:
            wait(self._jobs)
        for job in self._jobs:
            job.result()
        self._keep = ()


class PhysicsBatch:
    """Steps lists of (model, data) pairs ``nstep`` physics steps each, on up to ``threads``
    threads (the calling one included). Without the C ``mj_step`` (not found) it steps them in
    turn through the binding. A thread waiting for a pair that another is stepping spins, so
    more threads than free CPUs only cost time."""

    def __init__(self, *, threads: int = 1):
        try:
            k = -1 if isinstance(threads, bool) else operator.index(threads)
        except TypeError:
            k = -1
        if k < 1:
            raise ValueError(f"physics_threads must be an integer >= 1, got {threads!r}")
        self.threads = int(k)
        self._fn = mj_step_address()
        self._pool, self._pid = None, None

    def step(self, models, datas, nstep: int) -> None:
        """``mj_step`` ``nstep`` times for each pair (``models[i]``, ``datas[i]``); returns when all are done."""
        self.start(models, datas, nstep).finish()

    def start(self, models, datas, nstep: int) -> Pending:
        """Begin ``mj_step`` ``nstep`` times for each pair on the worker threads and return at once;
        the calling thread steps pairs too, in :meth:`Pending.wait` and :meth:`Pending.finish`
        (call ``finish`` in any case, ``wait`` for a pair before reading its data). With one
        thread, or without the C ``mj_step``, every pair is stepped here, before it returns."""
        import mujoco

        n = len(datas)
        slot = [-1] * n
        if self._fn is None:
            for m, d in zip(models, datas):
                mujoco.mj_step(m, d, nstep)
            return Pending(None, (), (), nstep, None, slot, [])
        direct = []
        for i, (m, d) in enumerate(zip(models, datas)):
            if d.maxuse_arena > ARENA_SHARE * m.narena:   # through the binding (module docstring)
                mujoco.mj_step(m, d, nstep)
            else:
                slot[i] = len(direct)
                direct.append(i)
        ma = np.fromiter((models[i]._address for i in direct), np.uint64, len(direct))
        da = np.fromiter((datas[i]._address for i in direct), np.uint64, len(direct))
        state = np.zeros(len(direct) + 1, np.int64)
        workers = min(self.threads - 1, len(direct) - 1)    # the calling thread steps pairs too
        if workers < 1:     # all here, in one call (stepping each pair when first waited for is slower)
            _serve(self._fn, ma, da, nstep, state)
            return Pending(self._fn, ma, da, nstep, state, slot, [])
        self._ensure_pool()
        jobs = [self._pool.submit(_serve, self._fn, ma, da, nstep, state) for _ in range(workers)]
        return Pending(self._fn, ma, da, nstep, state, slot, jobs, keep=(list(models), list(datas)))

    def _ensure_pool(self) -> None:
        if self._pool is None or self._pid != os.getpid():   # (a forked child has no workers)
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="gpp_sim-physics")
            self._pid = os.getpid()

    def close(self) -> None:
        """Stop the worker threads (a later :meth:`step` starts them again)."""
        if self._pool is not None and self._pid == os.getpid():
            self._pool.shutdown(wait=True)
        self._pool = None
