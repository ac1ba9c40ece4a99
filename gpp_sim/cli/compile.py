"""``gpp-sim compile``: build the planners' and the cost map's kernels ahead of time (numba.pycc).

With the build present and current, ``gpp-sim plan`` runs them without importing numba
(about a second less per process); without it, or after a source change, every command
uses numba's JIT as before (see :mod:`gpp_sim.kernels`). No C compiler: one warning line,
exit 0 (the JIT path stays in use).
"""

from __future__ import annotations

import os
import time

from ..errors import ConfigError, JobFailedError

HELP = "compile the planning kernels ahead of time so that gpp-sim plan starts without numba"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("compile", help=HELP, description=HELP + " (into ${XDG_CACHE_HOME:-~/.cache}/gpp_sim/aot; "
                              "a build from other sources is ignored, so run it again after a change)")
    p.set_defaults(execute=execute)


def execute(args) -> int:
    from .. import kernels

    folder = kernels.aot_dir()
    missing = kernels.compiler_missing() or kernels.pycc_missing()
    if missing:
        print(f"gpp-sim compile: warning: {missing}: the kernels stay JIT-compiled by numba "
              "(gpp-sim plan then imports numba, about a second more per process)")
        return 0
    ancestor = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if ancestor is not None and (not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK)):
        raise ConfigError(f"{folder}: cannot write the build there ({ancestor} is not a writable folder); "
                          "set XDG_CACHE_HOME to a writable folder")
    done = kernels.current_build(folder)
    if done is not None:
        print(f"{len(kernels.AOT_KERNELS)} kernels compiled ahead of time: {done} (up to date)")
        return 0
    t0 = time.perf_counter()
    try:
        path = kernels.build(folder)
    except Exception as exc:   # pycc / the C compiler: one line naming the step, not a traceback
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise JobFailedError(f"ahead-of-time build into {folder} failed ({type(exc).__name__}: {first}); "
                             "the kernels stay JIT-compiled") from exc
    print(f"{len(kernels.AOT_KERNELS)} kernels compiled ahead of time: {path} "
          f"(built in {time.perf_counter() - t0:.0f} s)")
    return 0
