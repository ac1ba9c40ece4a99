"""``gpp-sim batch``: run a scenario set closed-loop in parallel on Dask and summarise it.

Local processes (``--workers N``, default the CPU count) or an existing Dask
cluster (``--scheduler tcp://HOST:PORT``). Each finished scenario is appended to
``--out`` (JSONL, first line a header with the scenario-set key) and flushed;
``--resume`` continues a sweep of the same scenario set, running only the ids
not yet in the file (map paths are made absolute first, so the set's key does not
depend on the working directory). SIGINT / SIGTERM stop cleanly, keeping every
finished row. With --scheduler the workers must see the maps at the same paths.
Exit 0 when every scenario has a row (failed runs are data, listed in the
summary), 1 when the sweep stopped early or lost its cluster, 2 for bad input.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

from ..errors import ConfigError, JobFailedError


def add_parser(sub) -> None:
    p = sub.add_parser("batch", help="closed-loop scenario sweep on local processes or a Dask cluster",
                       description=__doc__.splitlines()[0])
    p.add_argument("scenarios", metavar="SCENARIOS", help="scenario YAML (explicit and generate: entries)")
    p.add_argument("--workers", type=int, help="local worker processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--out", default="results.jsonl", help="JSONL results file (default results.jsonl)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out: run only missing ids")
    p.add_argument("--timeout", type=float, metavar="S", help="wall-clock limit per scenario in seconds")
    p.add_argument("--limit", type=int, metavar="K", help="stop after K new rows (the rest can be --resume'd)")
    p.add_argument("--summary-md", metavar="OUT", help="write the summary as Markdown")
    p.add_argument("--summary-json", metavar="OUT", help="write the summary as JSON")
    p.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for --scheduler (default 5)")
    p.add_argument("--png", metavar="OUT", help="draw the runs on each map, coloured by status, beside a table")
    p.set_defaults(execute=execute)


def execute(args) -> int:
    from ..experiments.batch import ResultsFile, StopFlag, dask_client, run_sweep, summarize_rows, summary_markdown, summary_text, with_absolute_maps
    from ..experiments.scenarios import load_scenarios

    if args.workers is not None and args.scheduler:
        raise ConfigError("--workers sizes the local cluster; with --scheduler the cluster's workers are used")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    if args.timeout is not None and not args.timeout > 0:
        raise ConfigError(f"--timeout must be > 0 seconds, got {args.timeout}")
    if args.limit is not None and args.limit < 0:
        raise ConfigError(f"--limit must be >= 0, got {args.limit}")
    if not args.connect_timeout > 0:
        raise ConfigError(f"--connect-timeout must be > 0 seconds, got {args.connect_timeout}")
    from ..observers.progress import Progress, eta_text, rate_eta
    from .common import output_path

    md_path = output_path(args.summary_md, "--summary-md", example="summary.md")
    json_path = output_path(args.summary_json, "--summary-json", example="summary.json")
    png_path = output_path(args.png, "--png", suffixes=(".png",), example="batch.png")
    output_path(args.out, "--out", example="results.jsonl")
    scenarios = with_absolute_maps(load_scenarios(args.scenarios))
    if not scenarios:
        raise ConfigError(f"{args.scenarios}: holds no scenario")

    results = ResultsFile.open_for(args.out, scenarios, resume=args.resume, source=str(args.scenarios))
    stop = StopFlag()
    previous = {}

    def on_signal(signum, _frame):
        if stop.requested:  # second signal: leave now (rows on disk are complete)
            raise KeyboardInterrupt
        stop.set()
        print(f"gpp-sim batch: {signal.Signals(signum).name}: stopping; finished rows are kept in {args.out}",
              file=sys.stderr)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, on_signal)
    progress = Progress("batch", unit="scenario")
    count = {"done": 0, "errors": 0}
    try:
        todo = sum(1 for s in scenarios if s.id not in results.rows)
        if args.limit is not None:
            todo = min(todo, args.limit)
        progress.set_total(max(todo, 1))

        def text() -> str:
            done = count["done"]
            per_min, left = rate_eta(done, todo, progress.elapsed())
            errors = f", {count['errors']} error rows" if count["errors"] else ""
            return f"{done} / {todo} scenarios, {per_min:.1f} per min, ETA {eta_text(left)}{errors}"

        def on_row(row):
            count["done"] += 1
            count["errors"] += bool(row.get("error"))
            progress.update(count["done"], text)

        if todo:
            with dask_client(workers=args.workers, scheduler=args.scheduler,
                             connect_timeout=args.connect_timeout) as client:
                progress.t0 = progress.clock()      # the rate and ETA are the sweep's, not the cluster start's
                progress.stage(f"running {todo} scenarios on {len(client.scheduler_info().get('workers', {}))} "
                               "workers")
                progress.start_ticker(lambda: count["done"], text)
                if stop.requested:
                    report = None
                else:
                    report = run_sweep(client, scenarios, results, timeout=args.timeout, stop=stop,
                                       limit=args.limit, on_row=on_row)
        else:
            report = None
    finally:
        progress.close()
        results.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    rows = [results.rows[s.id] for s in scenarios if s.id in results.rows]
    summary = summarize_rows(rows)
    summary["scenario_set_key"] = results.key
    summary["results"] = str(args.out)
    summary["rows"] = len(rows)
    summary["scenarios"] = len(scenarios)
    print(summary_text(summary))
    if md_path is not None:
        md_path.write_text(summary_markdown(summary, title=f"Batch summary: {Path(args.scenarios).name}"))
    if json_path is not None:
        json_path.write_text(json.dumps(summary, indent=2) + "\n")
    if png_path is not None:
        from ..experiments.batch_plot import draw_batch

        draw_batch(rows, png_path, title=f"{Path(args.scenarios).name}: {len(rows)} runs")
        print(f"wrote {png_path}")
    done = len(rows)
    line = f"{done} of {len(scenarios)} scenarios have rows in {args.out}"
    if report is not None:
        line += (f" ({report.written} new in {report.elapsed_s:.1f} s, {report.errors} error rows, "
                 f"{report.already} already there)")
    print(line)
    if report is not None and report.lost:
        raise JobFailedError(f"{report.lost}; {len(scenarios) - done} scenarios not run; rerun with --resume")
    if stop.requested or (report is not None and report.interrupted):
        raise JobFailedError(f"stopped early: {len(scenarios) - done} scenarios not run; continue with --resume")
    return 0
