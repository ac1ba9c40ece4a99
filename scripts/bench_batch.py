"""Benchmark gpp-sim batch: scenarios per minute with 1 vs 2 local workers, and the per-scenario
overhead of the batch machinery as a fraction of the scenario's own run time.

    python scripts/bench_batch.py [--map maps/small.yaml] [--pairs 40] [--trials 3] [--workers 1 2]

Both worker counts run in this invocation, trials interleaved (1, 2, 1, 2, ...) so
that a change in the machine's load hits both alike. Per trial: a fresh
LocalCluster; each worker builds the map's world with one untimed warm-up
scenario (world build and numba cache loading are one-off costs per worker);
then the same scenario set is swept through ``run_sweep`` into a JSONL file and
timed from submission to the last row written.

The machine may be shared: each trial also reports its runs' wall / CPU time
(1.0 when the runs had their cores to themselves), and the speed-up is printed
both raw and load-normalised (each rate multiplied by that ratio).

Overhead per scenario (from the rows' ``batch`` timing, worker clocks):
``(task_s - run_s) + gap``, where ``task_s - run_s`` is the in-task work around
``sim.run`` (world-cache lookup, parameter mapping, row building) and ``gap`` is
the idle time of that worker between the end of its previous task and the start
of this one (result transfer, scheduling of the next task). It is divided by the
scenario's ``run_s``. The end-to-end overhead ``(elapsed x workers - sum run_s) /
sum run_s`` also counts the client side (result writing) and the idle tail.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gpp_sim.experiments.batch import ResultsFile, dask_client, run_scenario_task, run_sweep  # noqa: E402
from gpp_sim.experiments.scenarios import Scenario, load_scenarios  # noqa: E402


def scenario_set(map_path: Path, pairs: int, seed: int, min_d: float, max_d: float, folder: Path) -> list[Scenario]:
    f = folder / "bench_set.yaml"
    f.write_text(f"generate:\n  - {{map: {map_path.resolve()}, pairs: {pairs}, seed: {seed}, min_clearance: 0.3, "
                 f"min_distance: {min_d}, max_distance: {max_d}}}\n")
    return load_scenarios(f)


def trial(workers: int, scenarios: list[Scenario], folder: Path, n: int) -> dict:
    out = folder / f"trial{n}_w{workers}.jsonl"
    with dask_client(workers=workers) as client:
        addrs = list(client.scheduler_info()["workers"])
        warm = [client.submit(run_scenario_task, scenarios[0], None, workers=[a], pure=False, key=f"warm-{n}-{a}")
                for a in addrs]
        client.gather(warm)
        results = ResultsFile.open_for(out, scenarios, resume=False)
        report = run_sweep(client, scenarios, results)
        results.close()
    rows = list(results.rows.values())
    assert report.written == len(scenarios) and report.errors == 0, report
    per_worker: dict[str, list[dict]] = {}
    for r in rows:
        per_worker.setdefault(r["batch"]["worker"], []).append(r["batch"])
    ratios = []
    for b_list in per_worker.values():
        b_list.sort(key=lambda b: b["t_start"])
        prev_end = None
        for b in b_list:
            gap = 0.0 if prev_end is None else max(0.0, b["t_start"] - prev_end)
            ratios.append(((b["task_s"] - b["run_s"]) + gap) / b["run_s"])
            prev_end = b["t_end"]
    run_total = sum(r["batch"]["run_s"] for r in rows)
    return {"workers": workers, "elapsed_s": report.elapsed_s, "per_min": 60.0 * len(rows) / report.elapsed_s,
            "ratios": ratios, "end_to_end": (report.elapsed_s * workers - run_total) / run_total,
            "run_median_s": statistics.median(r["batch"]["run_s"] for r in rows),
            # wall / CPU time of the runs: 1.0 on free cores, larger when other processes take CPU
            "contention": sum(r["batch"]["run_s"] for r in rows) / sum(r["batch"]["run_cpu_s"] for r in rows),
            "used_workers": len(per_worker)}


def spread(v: list[float]) -> str:
    v = sorted(v)
    q = statistics.quantiles(v, n=10) if len(v) >= 10 else [v[0]] * 9
    return (f"median {statistics.median(v):.4f}, p10 {q[0]:.4f}, p90 {q[-1]:.4f}, "
            f"min {v[0]:.4f}, max {v[-1]:.4f} (n={len(v)})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", type=Path, default=ROOT / "maps" / "small.yaml")
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--min-distance", type=float, default=2.5)
    ap.add_argument("--max-distance", type=float, default=6.0)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args()
    print(f"machine: {os.cpu_count()} CPUs, load average at start {os.getloadavg()[0]:.2f} "
          f"(other processes share these CPUs)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenarios = scenario_set(a.map, a.pairs, a.seed, a.min_distance, a.max_distance, folder)
        print(f"scenario set: {len(scenarios)} random pairs on {a.map.name}, "
              f"{a.min_distance}-{a.max_distance} m apart")
        res: dict[int, list[dict]] = {w: [] for w in a.workers}
        for n in range(a.trials):
            for w in a.workers:
                t = trial(w, scenarios, folder, n)
                res[w].append(t)
                print(f"  trial {n} workers {w}: {t['elapsed_s']:.2f} s, {t['per_min']:.1f} scenarios/min "
                      f"(median run {t['run_median_s']:.3f} s, run wall/CPU {t['contention']:.2f}, "
                      f"{t['used_workers']} workers used, "
                      f"load {os.getloadavg()[0]:.2f})")
    base = a.workers[0]
    print()
    for w in a.workers:
        rates = [t["per_min"] for t in res[w]]
        print(f"workers {w}: scenarios/min median {statistics.median(rates):.1f} "
              f"(min {min(rates):.1f}, max {max(rates):.1f})")
    for w in a.workers[1:]:
        sp = [t["per_min"] / b["per_min"] for t, b in zip(res[w], res[base])]
        print(f"speed-up {w} vs {base} workers (paired trials): median {statistics.median(sp):.2f}x "
              f"(min {min(sp):.2f}x, max {max(sp):.2f}x)")
        # The same, with each trial's rate scaled by its runs' wall/CPU ratio: what the rate
        # would be if the runs had had their cores to themselves (removes the other processes'
        # load; the batch machinery's own costs stay in).
        spn = [(t["per_min"] * t["contention"]) / (b["per_min"] * b["contention"]) for t, b in zip(res[w], res[base])]
        print(f"speed-up {w} vs {base} workers, load-normalised (rate x run wall/CPU): median "
              f"{statistics.median(spn):.2f}x (min {min(spn):.2f}x, max {max(spn):.2f}x)")
    for w in a.workers:
        ratios = [r for t in res[w] for r in t["ratios"]]
        e2e = [t["end_to_end"] for t in res[w]]
        print(f"workers {w}: per-scenario overhead / run time: {spread(ratios)}")
        print(f"workers {w}: end-to-end overhead (elapsed x workers - sum run) / sum run: "
              f"median {statistics.median(e2e):.4f} (min {min(e2e):.4f}, max {max(e2e):.4f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
