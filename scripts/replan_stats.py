"""Plans per simulated minute and the planning time they cost, from result rows (JSONL).

    python scripts/replan_stats.py perception.jsonl [other.jsonl ...]

Reads the rows ``scripts/eval_perception.py`` / ``gpp-sim batch`` write (one run object per
line) and prints, per file: plans per simulated minute (median, min, max over runs), the
total planning time per run (``planning_time_total_s``: every plan of the run, the first
included) and its share of the run's wall time, and the mean time per plan. Rows written
before ``plans`` existed count ``replans + 1`` plans and have no planning total.
"""

from __future__ import annotations

import json
import statistics
import sys


def _spread(values) -> str:
    v = sorted(values)
    if not v:
        return "n/a"
    return f"median {statistics.median(v):.3g}  min {v[0]:.3g}  max {v[-1]:.3g}"


def main(paths: list[str]) -> int:
    if not paths:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    for path in paths:
        rows = [json.loads(line) for line in open(path) if line.strip()]
        rows = [r for r in rows if "batch_header" not in r and r.get("sim_time_s")]
        per_min, totals, share, per_plan = [], [], [], []
        for r in rows:
            plans = r.get("plans") or (r.get("replans", 0) + 1)
            per_min.append(plans / (r["sim_time_s"] / 60.0))
            total = r.get("planning_time_total_s")
            if total is not None and r.get("plans"):
                totals.append(total)
                per_plan.append(total / plans)
                if r.get("wall_time_s"):
                    share.append(total / r["wall_time_s"])
        print(f"{path}: {len(rows)} runs")
        print(f"  plans per simulated minute   {_spread(per_min)}")
        print(f"  planning time per run (s)    {_spread(totals)}")
        print(f"  share of the run's wall time {_spread(share)}")
        print(f"  time per plan (ms)           {_spread([1e3 * p for p in per_plan])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
