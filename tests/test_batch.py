"""gpp-sim batch: Dask sweeps give the simulator's own rows, lose and duplicate nothing, survive
failing, hanging and worker-killing scenarios, and refuse bad input with exit 2 and one line."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import pytest

from gpp_sim.experiments.batch import (HEADER_KEY, RUN_KEYS, TIMING_KEYS, ResultsFile, WorldCache, dask_client, run_scenario,
                           run_scenario_task, run_sweep, summarize_rows, summary_markdown)
from gpp_sim.cli import main
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import Scenario, load_scenarios, scenario_set_key
from gpp_sim.sim import SimParams, SimWorld, run

ROOT = Path(__file__).resolve().parents[1]
SMALL = maps_dir() / "small.yaml"
# Functions of this module travel to the worker processes by value (tests/ is not a package).
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _write_set(path: Path, pairs: int, *, seed: int = 3, min_d: float = 1.0, max_d: float = 2.5,
               bad: bool = True) -> Path:
    lines = ["scenarios:"]
    if bad:
        # two scenarios that cannot run: an unknown planner, and a goal inside the map's outer wall
        lines += ["  - {id: bogus-planner, map: %s, start: [1.0, 1.0, 0.0], goal: [2.5, 1.0, 0.0], planner: nope}"
                  % SMALL,
                  "  - {id: goal-in-wall, map: %s, start: [1.0, 1.0, 0.0], goal: [0.02, 0.02, 0.0]}" % SMALL]
    lines += ["generate:", f"  - {{map: {SMALL}, pairs: {pairs}, seed: {seed}, min_clearance: 0.3, "
                           f"min_distance: {min_d}, max_distance: {max_d}}}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def _strip(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in TIMING_KEYS}


def _read_rows(path: Path) -> tuple[dict, list[dict]]:
    lines = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
    assert HEADER_KEY in lines[0]
    assert all(HEADER_KEY not in r for r in lines[1:])
    return lines[0][HEADER_KEY], lines[1:]


@pytest.fixture(scope="module")
def sweep_set(tmp_path_factory) -> Path:
    return _write_set(tmp_path_factory.mktemp("batch") / "set.yaml", 14)


@pytest.fixture(scope="module")
def reference_rows(sweep_set) -> dict[str, dict]:
    """Rows of a plain sequential run in this process (no Dask), one world per map."""
    cache = WorldCache()
    return {s.id: run_scenario(s, cache=cache) for s in load_scenarios(sweep_set)}


def test_reference_rows_are_the_simulators_results(sweep_set, reference_rows):
    scenarios = load_scenarios(sweep_set)
    world = SimWorld.from_map(SMALL)
    for s in scenarios[2:5]:
        want = run(world, s.start, s.goal, params=SimParams(planner=s.planner)).to_json()
        got = reference_rows[s.id]
        assert got["status"] == "arrived" and got["error"] is None
        assert {k: got[k] for k in RUN_KEYS if k not in TIMING_KEYS} == \
               {k: want[k] for k in RUN_KEYS if k not in TIMING_KEYS}
        assert (got["scenario_id"], got["map"], got["planner"]) == (s.id, s.map, "gpp")
        assert got["start"] == list(s.start) and got["goal"] == list(s.goal)
    bogus, wall = reference_rows["bogus-planner"], reference_rows["goal-in-wall"]
    assert bogus["status"] == "error" and "nope" in bogus["error"] and bogus["error_type"] == "exception"
    assert wall["status"] == "error" and "goal" in wall["error"] and "wall" in wall["error"]
    assert all(wall[k] is None for k in RUN_KEYS if k not in ("status", "message"))


def test_two_local_worker_processes_give_the_rows_of_a_sequential_run(sweep_set, reference_rows, tmp_path):
    scenarios = load_scenarios(sweep_set)
    out = tmp_path / "r.jsonl"
    results = ResultsFile.open_for(out, scenarios, resume=False)
    with dask_client(workers=2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        report = run_sweep(client, scenarios, results)
    results.close()
    assert (report.written, report.errors, report.not_run) == (len(scenarios), 2, 0)
    header, rows = _read_rows(out)
    assert header["scenario_set_key"] == scenario_set_key(scenarios)
    assert sorted(r["scenario_id"] for r in rows) == sorted(s.id for s in scenarios)
    for r in rows:
        assert _strip(r) == _strip(reference_rows[r["scenario_id"]]), r["scenario_id"]
    workers = {r["batch"]["worker"] for r in rows}
    assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)
    # each worker built the small map's world once and reused it afterwards
    built = [r for r in rows if r["batch"]["world_cached"] is False]
    assert len(built) == 2 and {r["batch"]["worker"] for r in built} == workers


def test_interrupt_then_resume_loses_and_duplicates_nothing(sweep_set, reference_rows, tmp_path):
    out = tmp_path / "r.jsonl"
    cmd = [sys.executable, "-m", "gpp_sim", "batch", str(sweep_set), "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            cwd=tmp_path)
    k = 3
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_text().count("\n") >= 1 + k:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # as a Ctrl-C on a terminal: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "Traceback" not in err and "stopped early" in err
    before = out.read_bytes()
    _, rows_before = _read_rows(out)
    assert k <= len(rows_before) < len(reference_rows)

    assert main(["batch", str(sweep_set), "--workers", "2", "--out", str(out), "--resume"]) == 0
    after = out.read_bytes()
    assert after.startswith(before)  # finished rows untouched
    _, rows = _read_rows(out)
    ids = [r["scenario_id"] for r in rows]
    assert len(ids) == len(set(ids)) == len(reference_rows)
    for r in rows:
        assert _strip(r) == _strip(reference_rows[r["scenario_id"]])
    # a further resume has nothing to do and does not touch the file
    assert main(["batch", str(sweep_set), "--out", str(out), "--resume"]) == 0
    assert out.read_bytes() == after


def _misbehaving_task(s: Scenario, timeout):
    """Stand-in task: one scenario kills its worker process every time, one hangs where no check can
    stop it, one kills its worker only the first time (a lost worker: Dask must rerun it)."""
    if s.id.endswith("-000"):
        os._exit(3)
    if s.id.endswith("-001"):
        time.sleep(300)
    marker = s.params.get("kill_once_marker")
    if marker and not os.path.exists(marker):
        Path(marker).write_text("killed once")
        os._exit(4)
    return run_scenario(s, timeout=timeout)


def test_crashing_and_hanging_scenarios_become_error_rows_and_the_sweep_goes_on(tmp_path):
    scenarios = load_scenarios(_write_set(tmp_path / "s.yaml", 5, seed=5, bad=False))
    marker = tmp_path / "killed-once"
    scenarios[2] = dataclasses.replace(scenarios[2], params={"kill_once_marker": str(marker)})
    results = ResultsFile.open_for(tmp_path / "r.jsonl", scenarios, resume=False)
    t0 = time.monotonic()
    with dask_client(workers=2, allowed_failures=1) as client:
        report = run_sweep(client, scenarios, results, timeout=2.0, hard_grace=6.0, task=_misbehaving_task)
    results.close()
    assert time.monotonic() - t0 < 100
    _, rows = _read_rows(tmp_path / "r.jsonl")
    by_id = {r["scenario_id"]: r for r in rows}
    assert len(rows) == len(by_id) == len(scenarios) and report.not_run == 0
    crash = by_id[scenarios[0].id]
    hang = by_id[scenarios[1].id]
    assert crash["status"] == "error" and crash["error_type"] == "worker_lost"
    assert hang["status"] == "error" and hang["error_type"] == "timeout" and "8 s" in hang["error"]
    assert all(by_id[s.id]["status"] == "arrived" for s in scenarios[2:]), \
        {k: (r["status"], r["error"]) for k, r in by_id.items()}
    assert marker.read_text() == "killed once"  # scenarios[2] lost its worker once and was rerun


def test_cli_on_an_existing_dask_scheduler_gives_the_same_rows(sweep_set, reference_rows, tmp_path, capsys):
    import distributed

    out = tmp_path / "r.jsonl"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert main(["batch", str(sweep_set), "--scheduler", cluster.scheduler_address, "--out", str(out),
                     "--timeout", "60"]) == 0
    _, rows = _read_rows(out)
    assert sorted(r["scenario_id"] for r in rows) == sorted(reference_rows)
    for r in rows:
        assert _strip(r) == _strip(reference_rows[r["scenario_id"]])
    assert f"{len(rows)} of {len(rows)} scenarios have rows" in capsys.readouterr().out


def test_per_scenario_timeout_stops_a_long_run_with_an_error_row():
    s = Scenario("long", str(SMALL), (1.0, 1.0, 0.0), (6.5, 4.0, 1.57))
    row = run_scenario(s, timeout=0.05)
    assert row["status"] == "error" and row["error_type"] == "timeout"
    assert "0.05 s" in row["error"] and row["sim_time_s"] is None
    # the task wrapper off a Dask worker runs the same function
    assert run_scenario_task(Scenario("short", str(SMALL), (1.0, 1.0, 0.0), (2.5, 1.0, 0.0)))["status"] == "arrived"


def test_world_cache_keys_on_map_and_shaping_parameters_only():
    cache = WorldCache(max_worlds=2)
    w1, hit1 = cache.get(str(SMALL), {}, None)
    w2, hit2 = cache.get(str(SMALL), {"desired_linear_vel": 0.1, "planner": "navfn"}, None)
    w3, hit3 = cache.get(str(SMALL), {"inflation_radius": 0.3}, None)
    w4, hit4 = cache.get(str(SMALL), {}, 0.002)
    assert (hit1, hit2, hit3, hit4) == (False, True, False, False) and w1 is w2
    assert w3.costmap.params.inflation_radius == 0.3 and w4.model.opt.timestep == 0.002
    assert cache.builds == 3 and cache.get(str(SMALL), {}, None)[1] is False  # evicted (max_worlds=2)


def test_partial_last_line_is_dropped_on_resume_and_rerun(tmp_path):
    s = [Scenario(f"x{i}", str(SMALL), (1.0, 1.0, 0.0), (2.5, 1.0, 0.0)) for i in range(3)]
    out = tmp_path / "r.jsonl"
    rf = ResultsFile.open_for(out, s, resume=False)
    rf.append({"scenario_id": "x0", "status": "arrived"})
    assert not rf.append({"scenario_id": "x0", "status": "arrived"})  # never twice
    rf.close()
    whole = out.read_bytes()
    out.write_bytes(whole + b'{"scenario_id": "x1", "sta')  # writer killed mid-line
    rf = ResultsFile.open_for(out, s, resume=True)
    assert set(rf.rows) == {"x0"} and out.read_bytes().endswith(b'"sta')  # nothing touched before writing
    rf.append({"scenario_id": "x1", "status": "arrived"})
    rf.close()
    _, rows = _read_rows(out)
    assert [r["scenario_id"] for r in rows] == ["x0", "x1"] and out.read_bytes().startswith(whole)


def test_summary_rates_and_statistics_are_exact(tmp_path):
    rows = [
        {"scenario_id": "a", "map": "/m/one.yaml", "planner": "gpp", "status": "arrived", "sim_time_s": 10.0,
         "travelled_m": 2.0, "path_length_m": 2.0, "min_clearance_m": 0.2, "planning_time_s": 0.010},
        {"scenario_id": "b", "map": "/m/one.yaml", "planner": "navfn", "status": "collision", "sim_time_s": 3.0,
         "travelled_m": 1.0, "path_length_m": 4.0, "min_clearance_m": 0.0, "planning_time_s": 0.030},
        {"scenario_id": "c", "map": "/m/two.yaml", "planner": "gpp", "status": "arrived", "sim_time_s": 20.0,
         "travelled_m": 4.0, "path_length_m": 6.0, "min_clearance_m": 0.4, "planning_time_s": 0.020},
        {"scenario_id": "d", "map": "/m/two.yaml", "planner": "gpp", "status": "error", "sim_time_s": None,
         "path_length_m": None, "min_clearance_m": None, "planning_time_s": None, "error": "x"},
    ]
    s = summarize_rows(rows)
    o = s["overall"]
    assert o["n"] == 4 and o["rates"]["arrived_rate"] == 0.5 and o["rates"]["collision_rate"] == 0.25
    assert o["rates"]["error_rate"] == 0.25 and o["rates"]["timeout_rate"] == 0.0
    assert o["traversal_time_s"]["mean"] == 15.0  # arrived only
    assert o["path_length_m"]["mean"] == 4.0 and o["min_clearance_m"]["min"] == 0.0
    assert o["planning_time_s"]["median"] == 0.020
    assert set(s["per_map"]) == {"one", "two"} and s["per_map"]["two"]["rates"]["arrived_rate"] == 0.5
    assert s["per_planner"]["navfn"]["n"] == 1 and s["per_planner"]["gpp"]["traversal_time_s"]["max"] == 20.0
    md = summary_markdown(s)
    assert "| planner | navfn | 1 | 0.0% | 100.0% |" in md


def test_cli_writes_summary_files_from_the_rows(tmp_path, capsys, monkeypatch):
    scen = tmp_path / "s.yaml"
    scen.write_text("scenarios:\n  - {id: one, map: %s, start: [1.0, 1.0, 0.0], goal: [2.5, 1.0, 0.0]}\n" % SMALL)
    out, md, js = tmp_path / "r.jsonl", tmp_path / "s.md", tmp_path / "s.json"
    assert main(["batch", str(scen), "--workers", "1", "--out", str(out), "--summary-md", str(md),
                 "--summary-json", str(js)]) == 0
    _, rows = _read_rows(out)
    doc = json.loads(js.read_text())
    assert doc["overall"]["n"] == 1 and doc["overall"]["rates"]["arrived_rate"] == 1.0
    assert doc["overall"]["traversal_time_s"]["mean"] == rows[0]["sim_time_s"]
    assert doc["scenario_set_key"] == scenario_set_key(load_scenarios(scen))
    assert "| all | all | 1 | 100.0% |" in md.read_text()
    assert "1 of 1 scenarios have rows" in capsys.readouterr().out
    # the same set named by another path from another folder is the same sweep: nothing to rerun
    before = out.read_bytes()
    monkeypatch.chdir(tmp_path.parent)
    assert main(["batch", f"{tmp_path.name}/s.yaml", "--out", f"{tmp_path.name}/r.jsonl", "--resume"]) == 0
    assert out.read_bytes() == before


def test_barn_scenarios_are_in_step_with_their_script_and_start_and_goal_on_the_reference_path(extmaps, tmp_path):
    import importlib.util

    import numpy as np

    from gpp_sim.map.maps import OCCUPIED, OccupancyMap

    spec = importlib.util.spec_from_file_location("make_barn", ROOT / "scripts" / "make_barn_scenarios.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fresh = tmp_path / "barn.yaml"
    mod.make(extmaps / "barn", fresh)
    assert fresh.read_text() == (ROOT / "maps" / "barn_scenarios.yaml").read_text()
    scenarios = load_scenarios(ROOT / "maps" / "barn_scenarios.yaml")
    assert len(scenarios) == 2 * len(mod.FIRST_SET)
    for s in scenarios:
        n = int(Path(s.map).stem.split("_")[1])
        assert Path(s.map).resolve() == (extmaps / "barn" / f"barn_{n}.yaml").resolve()
        path = np.load(extmaps / "barn" / f"path_{n}.npy")
        ends = {tuple(np.round(mod.cell_to_world(*path[i]), 4)) for i in (0, -1)}
        assert {tuple(np.round(s.start[:2], 4)), tuple(np.round(s.goal[:2], 4))} == ends
        assert s.goal[1] > s.start[1] and s.start[2] == s.goal[2] == pytest.approx(math.pi / 2, abs=1e-6)
        occ = OccupancyMap.load(s.map)
        for pose in (s.start, s.goal):
            r, c = occ.world_to_cell(*pose[:2])
            assert occ.data[r, c] != OCCUPIED
            # the map cell is the grid cell the path names (grid column = map row, grid row = map column)
            grid = np.load(extmaps / "barn" / f"grid_{n}.npy")
            assert grid[c, r] == 0
    assert mod.barn_score(True, 10.0, 10.0) == 0.5 and mod.barn_score(True, 100.0, 10.0) == 0.125
    assert mod.barn_score(True, 40.0, 10.0) == 0.25 and mod.barn_score(False, 10.0, 10.0) == 0.0


# ----------------------------------------------------------------------------- bad input

def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_malformed_scenario_file_names_the_entry_and_key(tmp_path, capsys):
    scen = tmp_path / "bad.yaml"
    scen.write_text("scenarios:\n  - {id: ok, map: %s, start: [1, 1, 0], goal: [2, 1, 0]}\n"
                    "  - {id: broken, map: %s, start: [1, 1, 0], goal: [2, oops, 0]}\n" % (SMALL, SMALL))
    out = tmp_path / "r.jsonl"
    assert main(["batch", str(scen), "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "scenarios[1]" in line and "'goal'" in line and str(scen) in line
    assert not out.exists()
    scen.write_text("generate:\n  - {map: %s, pairs: 3, max_distnce: 4}\n" % SMALL)
    assert main(["batch", str(scen), "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "generate[0]" in line and "max_distnce" in line


def test_unreachable_scheduler_fails_within_ten_seconds(sweep_set, tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    t0 = time.monotonic()
    assert main(["batch", str(sweep_set), "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]) == 2
    assert time.monotonic() - t0 < 10
    line = _one_error_line(capsys)
    assert "tcp://127.0.0.1:1" in line and "scheduler" in line
    assert not out.exists()


def test_resume_with_results_of_another_scenario_set_is_refused_untouched(sweep_set, tmp_path, capsys):
    other = _write_set(tmp_path / "other.yaml", 4, seed=9, bad=False)
    out = tmp_path / "r.jsonl"
    rf = ResultsFile.open_for(out, load_scenarios(other), resume=False)
    rf.append({"scenario_id": "small-s9-000", "status": "arrived"})
    rf.close()
    before = out.read_bytes()
    assert main(["batch", str(sweep_set), "--workers", "1", "--out", str(out), "--resume"]) == 2
    line = _one_error_line(capsys)
    assert str(out) in line and "another scenario set" in line
    assert out.read_bytes() == before
    # and without --resume an existing results file is never overwritten
    assert main(["batch", str(other), "--workers", "1", "--out", str(out)]) == 2
    assert "--resume" in _one_error_line(capsys) and out.read_bytes() == before


@pytest.mark.parametrize("argv, needle", [
    (["--workers", "0"], "--workers"),
    (["--timeout", "-1"], "--timeout"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
])
def test_bad_options_exit_2(sweep_set, tmp_path, capsys, argv, needle):
    assert main(["batch", str(sweep_set), "--out", str(tmp_path / "r.jsonl"), *argv]) == 2
    assert needle in _one_error_line(capsys) and not (tmp_path / "r.jsonl").exists()
