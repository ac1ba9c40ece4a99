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
    p.set_defaults(execute=execute)


def _check_out(path: str | None, what: str) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{what} {p} is a folder; give a file name")
    if not p.parent.exists():
        raise ConfigError(f"{what} {p}: folder {p.parent} does not exist")
    return p


def execute(args) -> int:
    from ..batch import (ResultsFile, StopFlag, dask_client, run_sweep, summarize_rows, summary_markdown,
                         summary_text, with_absolute_maps)
    from ..scenarios import load_scenarios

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
    md_path = _check_out(args.summary_md, "--summary-md")
    json_path = _check_out(args.summary_json, "--summary-json")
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
    bar = None
    try:
        todo = sum(1 for s in scenarios if s.id not in results.rows)
        if args.limit is not None:
            todo = min(todo, args.limit)
        def on_row(row):
            if bar is not None:
                bar.update(1)
                if row.get("error"):
                    bar.set_postfix_str(f"last error: {row['scenario_id']}", refresh=False)

        if todo:
            with dask_client(workers=args.workers, scheduler=args.scheduler,
                             connect_timeout=args.connect_timeout) as client:
                if sys.stderr.isatty():  # started once the cluster is up, so the ETA is the sweep's
                    from tqdm import tqdm

                    bar = tqdm(total=todo, unit="scenario", desc="batch", file=sys.stderr, dynamic_ncols=True)
                if stop.requested:
                    report = None
                else:
                    report = run_sweep(client, scenarios, results, timeout=args.timeout, stop=stop,
                                       limit=args.limit, on_row=on_row)
        else:
            report = None
    finally:
        if bar is not None:
            bar.close()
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
