"""The package's numba kernels, run ahead-of-time compiled where a current build of them is present.

Importing numba and loading its cached kernels costs a fresh process about a second, several
times what ``gpp-sim plan`` itself needs. So every module decorates its kernels with this
module's :func:`njit` (in place of ``numba.njit``), which gives a :class:`Kernel`:

* called from Python, a kernel listed in :data:`AOT_KERNELS` runs the function that
  :func:`build` (``gpp-sim compile``) exported, with numba's own ahead-of-time compiler
  ``numba.pycc``, into ``${XDG_CACHE_HOME:-~/.cache}/gpp_sim/aot`` — when that extension was
  built from the current sources on this CPU (its name carries a hash of every ``gpp_sim``
  source file, the numba, llvmlite, numpy and Python versions and the CPU's model and flags)
  and the arguments have exactly the exported types (an extension called with other types
  would crash, so they are checked first);
* otherwise, and always when another numba kernel calls it (numba types a kernel through
  ``_numba_type_``, i.e. as its JIT dispatcher), it is ``numba.njit(**options)`` of the same
  function, created — and numba imported — at first use, cached by numba as before.

One source serves both ways; ``GPP_SIM_AOT=0`` ignores any build (the JIT path only).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

#: the kernels the planners and the cost map call from Python, with the exact types their
#: callers pass (C-contiguous arrays: ``[::1]``); ``module:function`` -> numba signature
AOT_KERNELS: dict[str, str] = {
    "gpp_sim.map.costmap:_lower_envelope": "u1[:, ::1](u1[:, ::1], u1[::1], i8)",
    "gpp_sim.map.costmap:_edge_cells": "UniTuple(i8[::1], 2)(u1[:, ::1])",
    "gpp_sim.map.costmap:_stamp": "u1[:, ::1](u1[:, ::1], i8[::1], i8[::1], u1[:, ::1], b1[:, ::1])",
    "gpp_sim.map.costmap:_combine": "u1[:, ::1](u1[:, ::1], u1[:, ::1], i8)",
    "gpp_sim.planner.costs:_translate": "i8(u1[:, ::1], f4[::1], f4[::1], i8)",
    "gpp_sim.world.scene:_cover_kernel": "i4[:, ::1](b1[:, ::1], b1[:, ::1])",
    "gpp_sim.planner.plan:_path_min_clearance": "f8(i8[::1], i8[::1], u1[:, ::1])",
    "gpp_sim.planner.expanders:bidirectional_search":
        "i8(f4[::1], i8, i8, i8, b1, i8, f8, i8, f8, f8, f8, f8[::1], u1[::1], i4[::1], i4[::1], i4[::1], f8[::1], "
        "u1[::1], i4[::1], i4[::1], i4[::1], i4[::1], i8, f8[::1], f8[::1], i8, i8, f8, f8, f8[::1], f8[::1], "
        "i8[::1], i8[::1], f8[::1], i4[::1], i4[::1], b1)",
    "gpp_sim.planner.expanders:potential_search":
        "i8(f4[::1], i8, i8, i8, b1, i8, f8, f8, f8, f8, f8[::1], u1[::1], i4[::1], i4[::1], i4[::1], i4[::1], i8, "
        "f8[::1])",
    "gpp_sim.planner.lower_bound:components":
        "i8(f4[::1], i8, i8, f4[::1], i4[::1], u8[::1], i4[::1], u1[::1], i4[::1], i4[::1], i4[::1], i4[::1], u1[::1], "
        "u1[::1], i8[::1], f8[::1])",
    "gpp_sim.planner.lower_bound:coarse_potential":
        "i8(f4[::1], i4[::1], i4[::1], i4[::1], i4[::1], u1[::1], u1[::1], i4[::1], i8, i8, i8, f8, f8, f8[::1], "
        "u1[::1], i4[::1], i4[::1], i4[::1], f8, f8, i8, f8, f8[::1])",
    "gpp_sim.planner.lower_bound:_bound_table": "i8(f8[::1], f8, f8)",
    "gpp_sim.planner.expanders:grid_search":
        "i8(u1[::1], f8[::1], i8, i8, i8, f8, b1, f8[::1], u1[::1], i4[::1], f8[::1], i4[::1], i4[::1], i8, f8[::1])",
    "gpp_sim.planner.traceback:gradient_descent": "i8(f8[::1], f4[::1], i8, f8, f8, i8, f8, f8[:, ::1], b1)",
    "gpp_sim.planner.traceback:parent_path": "i8(i4[::1], i8, i8[::1])",
    "gpp_sim.planner.planners:shortcut": "i8(u1[::1], i8, i8[::1], i8[::1])",
    "gpp_sim.planner.planners:meeting_routes": "i8(i4[::1], i8, f8[::1], f8[::1], f8, f4[::1], i8, i8, i8[::1])",
    "gpp_sim.planner.navfn:propagate":
        "b1(u1[::1], i8, i8, i8, f4[::1], f4[::1], i8[::1], f4[::1], i8[::1], i8, i8, f8, b1, f4[::1], b1[::1], "
        "i4[::1], i4[::1], i4[::1], i4[::1], i8, i8[::1])",
    "gpp_sim.planner.navfn:calc_path":
        "i8(f4[::1], f4[::1], f4[::1], i8, i8, i8, i8, i8, f4[::1], f4[::1], i4[::1], i8, i8[::1])",
    "gpp_sim.planner.global_planner:clear_endpoint": "i8(u1[::1], f4[::1], i8, i8, i8, i8, i8, b1, i4[::1], i8)",
    "gpp_sim.planner.global_planner:gradient_path":
        "i8(f4[::1], f4[::1], f4[::1], i8, i8, f8, f8, f8, f8, f4, f4[::1], f4[::1], i4[::1], i8, i8[::1])",
}

#: Python scalar types that numba types as each scalar code (what the JIT would compile for)
_SCALARS = {"i8": (int, np.int64), "i4": (np.int32,), "f8": (float, np.float64), "f4": (np.float32,),
            "b1": (bool, np.bool_), "u1": (np.uint8,)}


def aot_dir() -> Path:
    """Where builds live: ``${XDG_CACHE_HOME:-~/.cache}/gpp_sim/aot`` (the project's cache convention)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gpp_sim" / "aot"


def _version_file(package: str) -> bytes:
    """The installed package's ``_version.py`` (numba's and llvmlite's carry their versions), read
    without importing the package; empty where it is missing."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return b""
    path = Path(list(spec.submodule_search_locations)[0]) / "_version.py"
    return path.read_bytes() if path.is_file() else b""


def _cpu_identity() -> bytes:
    """The machine's CPU model and instruction-set flags (the build targets this CPU: a cache
    folder shared with another machine must not hand it there)."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return os.uname().machine.encode()
    first = text.split("\n\n", 1)[0].splitlines()
    return "\n".join(line for line in first if line.split(":")[0].strip() in ("model name", "flags", "Features",
                                                                           "CPU part")).encode()


def sources_key(package: Path) -> str:
    """Hash of every source file under ``package`` (a kernel's globals and helpers can live in
    any module), of the numba, llvmlite, numpy and Python versions and of the CPU."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        h.update(str(path.relative_to(package)).encode())
        h.update(path.read_bytes())
    h.update(_version_file("numba") + _version_file("llvmlite"))
    h.update(f"{np.__version__} {sys.version} {sys.implementation.cache_tag}".encode())
    h.update(_cpu_identity())
    return h.hexdigest()[:20]


@functools.lru_cache(maxsize=1)
def source_key() -> str:
    """:func:`sources_key` of this ``gpp_sim`` package: a build with another key is stale."""
    return sources_key(Path(__file__).resolve().parent)


def module_name() -> str:
    """The extension's module name for the current sources."""
    return f"gpp_sim_aot_{source_key()}"


def export_name(qualified: str) -> str:
    """``gpp_sim.planner.navfn:propagate`` -> ``gpp_sim_planner_navfn__propagate``."""
    module, func = qualified.split(":")
    return f"{module.replace('.', '_')}__{func}"


@functools.lru_cache(maxsize=8)
def load_extension(path: str):
    """The extension module built at ``path``."""
    spec = importlib.util.spec_from_file_location(Path(path).name.split(".")[0], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _argument_checks(signature: str) -> tuple[tuple[str, Any, int], ...]:
    """(kind, type, ndim) per argument of a signature in this module's notation (the return
    type may hold parentheses itself: ``UniTuple(i8[::1], 2)(...)``)."""
    depth, k = 0, len(signature) - 1
    while True:                     # the "(" matching the final ")": the argument list
        depth += {")": 1, "(": -1}.get(signature[k], 0)
        if depth == 0:
            break
        k -= 1
    inside = signature[k + 1:-1]
    checks = []
    for code, dims in re.findall(r"(\w+)(\[[^\]]*\])?", inside):
        if dims:
            checks.append(("array", np.dtype(code), dims.count(":") - dims.count("::")))
        else:
            checks.append(("scalar", _SCALARS[code], 0))
    return tuple(checks)


def arguments_match(checks, args) -> bool:
    """Whether ``args`` have exactly the exported types (numba's typing of them would give the signature)."""
    if len(args) != len(checks):
        return False
    for (kind, want, ndim), a in zip(checks, args):
        if kind == "scalar":
            if type(a) not in want:
                return False
        # flags.carray: C-contiguous, aligned and writeable in one flag (one flags object, not three)
        elif not (type(a) is np.ndarray and a.dtype == want and a.ndim == ndim and a.flags.carray):
            return False
    return True


class Kernel:
    """A numba kernel: the AOT export when one is usable for a Python call, else the JIT dispatcher."""

    def __init__(self, py_func: Callable, options: dict[str, Any]):
        self.py_func = py_func
        #: the ``numba.njit`` options (read by numba's inliner for ``inline="always"``)
        self.targetoptions = dict(options)
        self.qualified = f"{py_func.__module__}:{py_func.__qualname__}"
        self._dispatcher = None
        self._aot = None
        functools.update_wrapper(self, py_func)

    @property
    def dispatcher(self):
        """``numba.njit(**options)(py_func)``, made (and numba imported) on first use."""
        if self._dispatcher is None:
            import numba

            self._dispatcher = numba.njit(**self.targetoptions)(self.py_func)
        return self._dispatcher

    @property
    def _numba_type_(self):
        """What numba types this object as inside another kernel: the JIT dispatcher (an AOT
        function cannot be called from numba code)."""
        return self.dispatcher._numba_type_

    def aot_function(self):
        """The exported function with its argument checks, or None (not listed, no current build,
        ``GPP_SIM_AOT=0``); resolved once per process."""
        if self._aot is None:
            self._aot = False
            signature = AOT_KERNELS.get(self.qualified)
            if signature is not None and os.environ.get("GPP_SIM_AOT", "1") != "0":
                path = current_build()
                try:
                    fn = getattr(load_extension(str(path)), export_name(self.qualified), None) if path else None
                except ImportError:    # an unloadable file under the current name: the JIT, as without one
                    fn = None
                if fn is not None:
                    self._aot = (fn, _argument_checks(signature))
        return self._aot or None

    def __call__(self, *args):
        aot = self._aot if self._aot is not None else self.aot_function()
        if aot and arguments_match(aot[1], args):
            return aot[0](*args)
        d = self._dispatcher      # the property only on the first call (called every control period)
        return (d if d is not None else self.dispatcher)(*args)

    def __getattr__(self, name: str):
        # dispatcher attributes (signatures, overloads, ...) for tests and scripts
        if name.startswith("__") or name in ("_dispatcher", "_aot", "py_func", "targetoptions"):
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __reduce__(self):
        return _kernel, (self.qualified,)

    def __repr__(self) -> str:
        return f"Kernel({self.qualified})"


def njit(*args, **options):
    """``numba.njit`` with the same options, deferred: ``@njit(cache=True)`` or ``@njit``."""
    if args and callable(args[0]) and not options:
        return Kernel(args[0], {})
    return lambda func: Kernel(func, options)


def _kernel(qualified: str) -> Kernel:
    module, func = qualified.split(":")
    return getattr(importlib.import_module(module), func)


def compiler_missing() -> str | None:
    """Why no extension can be built here (no C compiler), or None."""
    cc = os.environ.get("CC", "cc").split()[0]
    if shutil.which(cc) or shutil.which("gcc") or shutil.which("clang"):
        return None
    return f"no C compiler found ({cc}, gcc, clang)"


def pycc_missing() -> str | None:
    """Why numba's ahead-of-time compiler is not usable here (a numba without ``numba.pycc``), or None."""
    return None if importlib.util.find_spec("numba.pycc") is not None else "this numba has no numba.pycc"


def current_build(folder: str | os.PathLike | None = None) -> Path | None:
    """The extension built from the current sources in ``folder`` (default :func:`aot_dir`), or None."""
    out = Path(folder) if folder is not None else aot_dir()
    found = sorted(out.glob(f"{module_name()}.*.so")) + sorted(out.glob(f"{module_name()}.*.pyd"))
    return found[0] if found else None


#: builds from other sources (other checkouts, older commits) kept beside the current one
KEEP_BUILDS = 4


def build(folder: str | os.PathLike | None = None) -> Path:
    """Compile :data:`AOT_KERNELS` with ``numba.pycc`` for this machine's CPU into ``folder``
    (default :func:`aot_dir`) unless :func:`current_build` is there; of the builds from other
    sources there, the newest :data:`KEEP_BUILDS` stay. Returns the extension's path. Needs numba and a C compiler (:func:`compiler_missing`)."""
    out = Path(folder) if folder is not None else aot_dir()
    done = current_build(out)
    if done is not None:
        return done
    import warnings

    with warnings.catch_warnings():      # "pycc is pending deprecation" (numba 0.57+): it still works
        warnings.simplefilter("ignore")
        from numba.pycc import CC

    out.mkdir(parents=True, exist_ok=True)
    cc = CC(module_name())
    # linked in a private folder and moved into place whole: a process starting meanwhile
    # finds the previous state, never a half-written extension
    work = Path(tempfile.mkdtemp(prefix=".building-", dir=out))
    try:
        cc.output_dir = str(work)
        cc.target_cpu = "host"          # as the JIT does: the build serves this machine only
        cc.verbose = False
        for qualified, signature in AOT_KERNELS.items():
            cc.export(export_name(qualified), signature)(_kernel(qualified).py_func)
        cc.compile()
        made = current_build(work)
        os.replace(made, out / made.name)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    built = current_build(out)
    # other checkouts (other keys) may share the folder: keep the newest few builds
    others = sorted((p for p in out.glob("gpp_sim_aot_*") if p != built), key=lambda p: p.stat().st_mtime)
    for old in others[:-KEEP_BUILDS]:
        old.unlink()
    return built


class _Intrinsic:
    """A numba intrinsic that kernels call by name, made (numba imported) when a kernel that
    calls it is first compiled; called from Python it runs ``python`` instead."""

    def __init__(self, make: Callable, python: Callable):
        self._make, self._python = make, python
        self._intrinsic = None

    def __call__(self, *args):
        return self._python(*args)

    @property
    def _numba_type_(self):
        if self._intrinsic is None:
            self._intrinsic = self._make()
        from numba.core.registry import cpu_target

        typing = cpu_target.typing_context
        typing.refresh()            # the intrinsic's template, registered when it was made
        return typing.resolve_value_type(self._intrinsic)


def _prefetch_intrinsic():
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic

    @intrinsic
    def prefetch(typingctx, a, i):
        def codegen(context, builder, signature, args):
            data = context.make_array(signature.args[0])(context, builder, args[0]).data
            i8p = ir.IntType(8).as_pointer()
            i32 = ir.IntType(32)
            fn = builder.module.declare_intrinsic("llvm.prefetch", (i8p,),
                                                  ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]))
            builder.call(fn, [builder.bitcast(builder.gep(data, [args[1]]), i8p), i32(0), i32(3), i32(1)])
            return context.get_dummy_value()

        return types.void(a, i), codegen

    return prefetch


#: ``prefetch(a, i)`` inside a kernel: a hint that the cache line of ``a[i]`` is read soon
#: (LLVM's ``llvm.prefetch``: read, all cache levels). It changes no result; ``a[i]`` need not be
#: valid (a prefetch never faults). Called from Python it does nothing.
prefetch = _Intrinsic(_prefetch_intrinsic, lambda a, i: None)


@functools.lru_cache(maxsize=1)
def _atomic_intrinsics():
    """The three atomic intrinsics, made once (numba imported)."""
    from numba.core import types
    from numba.extending import intrinsic

    def element(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.gep(ary.data, [args[1]])

    def operands(context, builder, signature, args):
        """The element's pointer and the value as int64 (the intrinsics that write)."""
        val = context.cast(builder, args[2], signature.args[2], types.int64)
        return element(context, builder, signature, args), val

    def int64_element(a, i, *v):
        return (isinstance(a, types.Array) and a.dtype == types.int64 and a.ndim == 1 and a.layout == "C"
                and all(isinstance(t, types.Integer) for t in (i, *v)))

    @intrinsic
    def atomic_add(typingctx, a, i, v):
        def codegen(context, builder, signature, args):
            return builder.atomic_rmw("add", *operands(context, builder, signature, args), "acq_rel")

        return (types.int64(a, i, v), codegen) if int64_element(a, i, v) else None

    @intrinsic
    def load_acquire(typingctx, a, i):
        def codegen(context, builder, signature, args):
            return builder.load_atomic(element(context, builder, signature, args), "acquire", 8)

        return (types.int64(a, i), codegen) if int64_element(a, i) else None

    @intrinsic
    def store_release(typingctx, a, i, v):
        def codegen(context, builder, signature, args):
            ptr, val = operands(context, builder, signature, args)
            builder.store_atomic(val, ptr, "release", 8)
            return context.get_dummy_value()

        return (types.void(a, i, v), codegen) if int64_element(a, i, v) else None

    return atomic_add, load_acquire, store_release


# their Python forms (under the GIL a plain access is atomic enough for Python callers, which
# never race a kernel through them)
def _atomic_add_python(a, i, v):
    old = int(a[i])
    a[i] = old + v
    return old


def _load_python(a, i):
    return int(a[i])


def _store_python(a, i, v):
    a[i] = v


#: ``atomic_add(a, i, v)``, ``load_acquire(a, i)``, ``store_release(a, i, v)`` on element ``i``
#: of a C-contiguous 1-d int64 array inside a kernel: LLVM's ``atomicrmw add`` (acq_rel,
#: returns the old value), an acquire load and a release store, for kernels that share an
#: array across threads without the GIL. ``i`` must lie in ``[0, len(a))``: no bounds check,
#: no negative indexing. (A kernel's numba cache does not see a change here: clear the
#: callers' ``__pycache__`` after editing an intrinsic.)
atomic_add = _Intrinsic(lambda: _atomic_intrinsics()[0], _atomic_add_python)
load_acquire = _Intrinsic(lambda: _atomic_intrinsics()[1], _load_python)
store_release = _Intrinsic(lambda: _atomic_intrinsics()[2], _store_python)


def _call_c2_intrinsic():
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic

    @intrinsic
    def call_c2(typingctx, fn, a, b):
        if not all(isinstance(t, types.Integer) for t in (fn, a, b)):
            return None

        def codegen(context, builder, signature, args):
            i8p = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p])
            f, x, y = (context.cast(builder, v, t, types.uint64) for v, t in zip(args, signature.args))
            builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(x, i8p), builder.inttoptr(y, i8p)])
            return context.get_dummy_value()

        return types.void(fn, a, b), codegen

    return call_c2


def _call_c2_python(fn: int, a: int, b: int) -> None:
    import ctypes

    ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(int(fn))(int(a), int(b))


#: ``call_c2(fn, a, b)``: call the C function ``void f(void *, void *)`` at address ``fn`` with
#: the addresses ``a`` and ``b`` (integers), e.g. ``mj_step(m, d)`` from a kernel that runs
#: without the GIL. The caller keeps what the addresses point to alive.
call_c2 = _Intrinsic(_call_c2_intrinsic, _call_c2_python)
