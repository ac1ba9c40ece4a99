"""Many episodes' physics stepped one control period each, the MuJoCo calls spread over threads.

MuJoCo's Python binding releases the GIL inside ``mj_step`` but needs it back after every call,
so threads that loop over ``mujoco.mj_step`` wait on each other (and on any Python the calling
thread runs). Here each thread runs one compiled loop that calls the C ``mj_step`` of the
binding's own ``libmujoco`` for its share of the episodes without the GIL; the GIL is taken
only to start and to end that loop. Each episode's model and data are its own, so the result of
every episode is bit for bit what ``mujoco.mj_step(model, data, nstep)`` gives, whatever the
number of threads.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

from ..kernels import call_c2, njit


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # not on Linux
        return os.cpu_count() or 1


def mj_step_address() -> int | None:
    """Address of ``mj_step`` in the ``libmujoco`` that the ``mujoco`` package loaded (its own
    folder's copy: the same library, not a second instance), or None where it is not found."""
    import mujoco

    folder = Path(mujoco.__file__).resolve().parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(folder.glob(pattern)):
            try:
                return ctypes.cast(ctypes.CDLL(str(path)).mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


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
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise ValueError(f"physics_threads must be an integer >= 1, got {threads!r}")
        self.threads = threads
        self._fn = mj_step_address()
        self._pool, self._pid = None, None

    def step(self, models, datas, nstep: int) -> None:
        """``mj_step`` ``nstep`` times for each pair (``models[i]``, ``datas[i]``); returns when all are done."""
        n = len(datas)
        if n == 0:
            return
        if self._fn is None:
            import mujoco

            for m, d in zip(models, datas):
                mujoco.mj_step(m, d, nstep)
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
        work()
        for job in jobs:
            job.result()

    def close(self) -> None:
        """Stop the worker threads (a later :meth:`step` starts them again)."""
        if self._pool is not None and self._pid == os.getpid():
            self._pool.shutdown(wait=True)
        self._pool = None
