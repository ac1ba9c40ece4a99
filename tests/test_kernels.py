"""Ahead-of-time kernels (gpp_sim.kernels): the same plans as numba's JIT, bit for bit; a plan
process without numba; stale builds and other argument types fall back to the JIT; numba
kernels that call a listed kernel still get its JIT dispatcher.

The extension is built once per test session (numba.pycc, about 20 s on 2 cores; copied
instead where ``gpp-sim compile`` has made the current one) into a temporary XDG_CACHE_HOME;
each side runs in its own process, so the test process's own kernels are not involved."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gpp_sim import kernels

# plans every pair with every planner; prints what was imported and which kernels ran AOT
PLANS = r"""
import json, sys
import numpy as np
mapfile, pairs, out = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
from gpp_sim import kernels
from gpp_sim.map.costmap import Costmap
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.nav.param_tree import load_config
from gpp_sim.planner import PLANNERS, make_planner
from gpp_sim.world.scene import planning_costmap
config = load_config(None)
occ = OccupancyMap.load(mapfile)
cm = Costmap.from_occupancy(occ, config.global_costmap)
report = {"numba_after": {}}
arrays = {"cost": cm.cost, "planning": planning_costmap(occ, config.world, config.global_costmap).cost}   # gpp-sim plan's
few = np.zeros((40, 40), np.int8)
few[[5, 20, 33], [7, 20, 30]] = 100                  # few lethal cells: inflated by the stamp
arrays["few"] = Costmap.from_occupancy(few, config.global_costmap).cost
for name in ["gpp", "gpp-coarse", *[p for p in PLANNERS if p != "gpp"]]:
    if name == "gpp-coarse":
        planner = make_planner("gpp", config.planner.params, heuristic="coarse")
    else:
        planner = make_planner(name, config.planner.params)
    for k, (s, g) in enumerate(pairs):
        arrays[f"{name}_{k}"] = planner.plan(cm, tuple(s), tuple(g)).poses
    report["numba_after"][name] = "numba" in sys.modules
report["aot"] = {q: kernels._kernel(q).aot_function() is not None for q in kernels.AOT_KERNELS}
import numba
report["jit_signatures"] = {q: [str(s) for s in kernels._kernel(q).dispatcher.signatures] for q in kernels.AOT_KERNELS}
np.savez(out, **arrays)
print(json.dumps(report))
"""

# a numba kernel calling a listed kernel: numba must see the JIT dispatcher, not the AOT function
NUMBA_CALLER = r"""
import sys
import numpy as np
from gpp_sim import kernels
from gpp_sim.planner import plan as pl
rows, cols = np.array([2, 3], np.int64), np.array([2, 4], np.int64)
cost = np.zeros((8, 8), np.uint8)
cost[5, 5] = 254
direct = pl._path_min_clearance(rows, cols, cost)
assert pl._path_min_clearance.aot_function() is not None, "the AOT build is not in use"
assert "numba" not in sys.modules
caller = kernels.njit(lambda r, c, m: pl._path_min_clearance(r, c, m) + 0.0)
print(direct, caller(rows, cols, cost))
"""


@pytest.fixture(scope="session")
def aot_cache(tmp_path_factory) -> Path:
    """An XDG_CACHE_HOME holding the build of the current sources: a copy of the user's
    current build where ``gpp-sim compile`` made one (same key: same sources, versions and
    CPU), else built here (CI)."""
    missing = kernels.compiler_missing()
    if missing:
        pytest.skip(missing)
    home = tmp_path_factory.mktemp("xdg_cache")
    folder = home / "gpp_sim" / "aot"
    mine = kernels.current_build()
    if mine is not None:
        folder.mkdir(parents=True)
        shutil.copy(mine, folder / mine.name)
    kernels.build(folder)
    assert kernels.current_build(folder) is not None
    return home


def _run(code: str, *args: str, env: dict) -> str:
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip().splitlines()[-1]


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("GPP_SIM_AOT", "XDG_CACHE_HOME")}
    return dict(env, **extra)


@pytest.fixture(scope="module")
def hospital_pairs(extmaps):
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.experiments.scenarios import random_pairs

    mapfile = extmaps / "ros" / "aws_hospital" / "hospital.yaml"
    pairs = random_pairs(OccupancyMap.load(mapfile), 3, seed=12, min_distance=20.0)
    return mapfile, [[list(s), list(g)] for s, g in pairs]


def test_aot_plans_equal_jit_plans_bit_for_bit(aot_cache, hospital_pairs, tmp_path):
    mapfile, pairs = hospital_pairs
    aot = json.loads(_run(PLANS, str(mapfile), json.dumps(pairs), str(tmp_path / "aot.npz"),
                          env=_env(XDG_CACHE_HOME=str(aot_cache))))
    jit = json.loads(_run(PLANS, str(mapfile), json.dumps(pairs), str(tmp_path / "jit.npz"),
                          env=_env(XDG_CACHE_HOME=str(aot_cache), GPP_SIM_AOT="0")))
    assert all(aot["aot"].values()), aot["aot"]            # every listed kernel ran from the build ...
    assert not any(jit["aot"].values())                    # ... and none did with GPP_SIM_AOT=0
    # no planner needed numba with the build present (the report imports it afterwards)
    assert not any(aot["numba_after"].values()), aot["numba_after"]
    a, j = np.load(tmp_path / "aot.npz"), np.load(tmp_path / "jit.npz")
    assert sorted(a.files) == sorted(j.files) and len(a.files) == 3 + len(pairs) * len(aot["numba_after"])
    for name in a.files:
        assert a[name].shape == j[name].shape and a[name].size > 0, name
        assert a[name].tobytes() == j[name].tobytes(), name
    # the JIT compiled each listed kernel for exactly the exported signature: the callers pass those types
    from numba.core.sigutils import normalize_signature

    for qualified, signature in kernels.AOT_KERNELS.items():
        args, _ = normalize_signature(signature)
        assert jit["jit_signatures"][qualified] == [str(tuple(args))], (
            f"{qualified}: the callers pass {jit['jit_signatures'][qualified]}; update gpp_sim.kernels.AOT_KERNELS")


def test_plan_command_runs_without_numba(aot_cache, extmaps, tmp_path):
    mapfile = extmaps / "ros" / "aws_hospital" / "hospital.yaml"
    code = ("import json, sys\nfrom gpp_sim.cli import main\n"
            "rc = main(sys.argv[1:])\nprint(json.dumps([rc, 'numba' in sys.modules]))")
    out = tmp_path / "plan.json"
    rc, numba_loaded = json.loads(_run(code, "plan", "--map", str(mapfile), "--start", "3.175", "5.725",
                                       "--goal", "6.575", "-34.425", "--json", str(out),
                                       env=_env(XDG_CACHE_HOME=str(aot_cache))))
    assert rc == 0 and not numba_loaded
    doc = json.loads(out.read_text())
    assert doc["ok"] and doc["path_size"] > 1000


def test_numba_callers_get_the_jit_dispatcher(aot_cache):
    direct, via_numba = map(float, _run(NUMBA_CALLER, env=_env(XDG_CACHE_HOME=str(aot_cache))).split())
    assert direct == via_numba == 5.0                  # squared cells to the nearest lethal cell


def test_stale_or_missing_build_falls_back_to_the_jit(aot_cache, tmp_path, monkeypatch):
    from gpp_sim.planner import plan as pl

    # a build from other sources: same folder layout, another key in the name
    stale = tmp_path / "gpp_sim" / "aot"
    stale.mkdir(parents=True)
    built = kernels.current_build(aot_cache / "gpp_sim" / "aot")
    shutil.copy(built, stale / built.name.replace(kernels.source_key(), "0" * 20))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("GPP_SIM_AOT", raising=False)
    assert kernels.current_build() is None
    k = kernels.Kernel(pl._path_min_clearance.py_func, {"cache": True})
    k.qualified = "gpp_sim.planner.plan:_path_min_clearance"
    assert k.aot_function() is None
    rows, cols = np.array([1], np.int64), np.array([1], np.int64)
    lethal = np.zeros((4, 4), np.uint8)
    lethal[3, 3] = 254
    assert k(rows, cols, lethal) == 8.0
    assert k._dispatcher is not None and len(k.dispatcher.signatures) == 1   # the JIT ran it
    # a file under the current name that does not load (a broken copy): the JIT as well
    broken = tmp_path / "broken"
    (broken / "gpp_sim" / "aot").mkdir(parents=True)
    (broken / "gpp_sim" / "aot" / built.name).write_bytes(b"not an extension")
    monkeypatch.setenv("XDG_CACHE_HOME", str(broken))
    k2 = kernels.Kernel(pl._path_min_clearance.py_func, {"cache": True})
    k2.qualified = k.qualified
    assert kernels.current_build() is not None and k2.aot_function() is None
    assert k2(rows, cols, lethal) == 8.0


def test_source_key_follows_every_source_file(tmp_path):
    package = Path(kernels.__file__).resolve().parent
    copy = tmp_path / "gpp_sim"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert kernels.sources_key(copy) == kernels.source_key()
    target = copy / "planner" / "params.py"          # not a kernel module: its constants can reach kernels
    target.write_text(target.read_text() + "\n")
    assert kernels.sources_key(copy) != kernels.source_key()


def test_other_argument_types_go_to_the_jit(aot_cache):
    """An extension called with other types would crash; the checks send such calls to the JIT."""
    checks = kernels._argument_checks(kernels.AOT_KERNELS["gpp_sim.planner.plan:_path_min_clearance"])
    rows, lethal = np.array([1, 2], np.int64), np.zeros((4, 4), np.uint8)
    assert kernels.arguments_match(checks, (rows, rows, lethal))
    assert not kernels.arguments_match(checks, (rows.astype(np.int32), rows, lethal))     # dtype
    assert not kernels.arguments_match(checks, (np.arange(4)[::2], rows, lethal))        # not contiguous
    assert not kernels.arguments_match(checks, (rows, rows, np.asfortranarray(np.zeros((4, 3), np.uint8))))
    assert not kernels.arguments_match(checks, (rows, rows, np.zeros((4, 4), bool)))                # dtype
    ro = rows.copy()
    ro.flags.writeable = False
    assert not kernels.arguments_match(checks, (ro, rows, lethal))                        # read-only
    assert not kernels.arguments_match(checks, (rows, rows))                              # arity
    scalar = kernels._argument_checks("i8(i8, f8, b1)")
    assert kernels.arguments_match(scalar, (1, 1.0, True))
    assert not kernels.arguments_match(scalar, (True, 1.0, True))                         # bool is not i8
    assert not kernels.arguments_match(scalar, (1, 1, True))                              # int is not f8


def test_compile_command_without_a_compiler_keeps_the_jit(tmp_path, monkeypatch, capsys):
    from gpp_sim.cli import main

    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-cc")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert main(["compile"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "no C compiler" in out[0] and "JIT" in out[0]
    assert not (tmp_path / "gpp_sim").exists()


def test_compile_command_refuses_an_unwritable_cache(tmp_path, monkeypatch, capsys):
    from gpp_sim.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    assert main(["compile"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(blocker) in err[0] and "XDG_CACHE_HOME" in err[0]


def test_compile_command_reports_a_current_build(aot_cache, monkeypatch, capsys):
    from gpp_sim.cli import main

    monkeypatch.setenv("XDG_CACHE_HOME", str(aot_cache))
    assert main(["compile"]) == 0
    line = capsys.readouterr().out.strip()
    assert "up to date" in line and str(kernels.current_build(aot_cache / "gpp_sim" / "aot")) in line


def test_atomic_intrinsics_in_a_kernel_and_from_python():
    """atomic_add returns the old value and adds, load_acquire reads, store_release writes, in a
    compiled kernel (with several threads claiming slots: each claimed once) and in their
    Python forms."""
    import threading

    from gpp_sim.kernels import atomic_add, load_acquire, njit, store_release

    @njit(nogil=True)
    def claim(state, hits, n):
        while True:
            k = atomic_add(state, n, 1)
            if k >= n:
                return
            store_release(hits, k, load_acquire(hits, k) + 1)

    n = 20000
    state, hits = np.zeros(n + 1, np.int64), np.zeros(n, np.int64)
    claim(state[:1].copy(), np.zeros(1, np.int64), 0)          # compiled before the threads start
    threads = [threading.Thread(target=claim, args=(state, hits, n)) for _ in range(3)]
    for t in threads:
        t.start()
    claim(state, hits, n)
    for t in threads:
        t.join()
    assert (hits == 1).all() and state[n] == n + 4             # one failed claim per thread
    from numba.core.errors import TypingError

    with pytest.raises(TypingError):                           # strided: refused, not misread
        claim(state[::2], hits, 3)
    a = np.array([5, 7], np.int64)
    assert atomic_add(a, 1, 3) == 7 and a[1] == 10
    assert load_acquire(a, 0) == 5
    store_release(a, 0, -2)
    assert a[0] == -2
