"""Many episodes' physics stepped one control period each, the MuJoCo calls spread over threads.

MuJoCo's Python binding releases the GIL inside ``mj_step`` but needs it back after every call,
so threads that loop over ``mujoco.mj_step`` wait on each other (and on any Python the calling
thread runs). Here the episodes are cut into chunks that the threads take in turn; a chunk is
one compiled loop that calls the C ``mj_step`` of the binding's own ``libmujoco`` (the copy
already loaded, checked by its version) without the GIL, which is taken only between chunks.
Each episode's model and data are its own, so every episode's data ends bit for bit as
``mujoco.mj_step(model, data, nstep)`` leaves it, whatever the number of threads.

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

from ..kernels import call_c2, njit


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

#: a batch is cut into about this many chunks per thread (see :meth:`PhysicsBatch.step`)
CHUNKS_PER_THREAD = 4


@njit(nogil=True, cache=True)
def _step_all(fn, models, datas, nstep):
    """``nstep`` calls of the C function ``fn(model, data)`` for each (model, data) address pair."""
    for i in range(models.shape[0]):
        for _ in range(nstep):
            call_c2(fn, models[i], datas[i])


class PhysicsBatch:
    """Steps lists of (model, data) pairs ``nstep`` physics steps each, on up to ``threads``
    threads (the calling one included). Without the C ``mj_step`` (not found) it steps them in
    turn through the binding."""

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
        import mujoco

        if self._fn is None:
            for m, d in zip(models, datas):
                mujoco.mj_step(m, d, nstep)
            return
        full = [k for k, (m, d) in enumerate(zip(models, datas)) if d.maxuse_arena > ARENA_SHARE * m.narena]
        if full:        # (never seen: a robot's period uses kilobytes of a 13 MB arena)
            for k in full:
                mujoco.mj_step(models[k], datas[k], nstep)
            models = [m for k, m in enumerate(models) if k not in full]
            datas = [d for k, d in enumerate(datas) if k not in full]
        n = len(datas)
        if n == 0:
            return
        ma = np.fromiter((m._address for m in models), np.uint64, n)
        da = np.fromiter((d._address for d in datas), np.uint64, n)
        k = min(self.threads, n)
        if k == 1:
            _step_all(self._fn, ma, da, nstep)
            return
        if self._pool is None or self._pid != os.getpid():   # (a forked child has no workers)
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="gpp_sim-physics")
            self._pid = os.getpid()
        # small chunks taken in turn by whichever thread is free: the calling thread's caches are
        # cold after the episodes' Python, a worker's are not, so equal shares would wait on it
        size = max(1, n // (CHUNKS_PER_THREAD * k))
        chunks = iter(range(0, n, size))     # next() on it is atomic under the GIL

        def work():
            for lo in chunks:
                _step_all(self._fn, ma[lo:lo + size], da[lo:lo + size], nstep)

        jobs = [self._pool.submit(work) for _ in range(k - 1)]
        try:
            work()
        finally:        # (a KeyboardInterrupt here must not leave workers stepping these datas)
            wait(jobs)
        for job in jobs:
            job.result()

    def close(self) -> None:
        """Stop the worker threads (a later :meth:`step` starts them again)."""
        if self._pool is not None and self._pid == os.getpid():
            self._pool.shutdown(wait=True)
        self._pool = None
