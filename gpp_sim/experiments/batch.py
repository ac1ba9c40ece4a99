"""Scenario sweeps on Dask: many closed-loop runs on local processes or a cluster.

The sweep engine is Dask distributed, for both cases: ``--workers N`` starts a
``LocalCluster`` of N single-threaded worker processes on loopback, and
``--scheduler ADDRESS`` connects a ``Client`` to an existing cluster (the
workers must have gpp_sim installed and see the map files at the same paths).

How it works:

- Each scenario is one task (:func:`run_scenario_task`), submitted as a future.
  A task never raises: any error in the scenario (bad planner name, pose in a
  wall, ...) comes back as an *error row* (``status: "error"``, ``error`` text).
- Each worker keeps a :class:`WorldCache` on its ``distributed.Worker`` object
  (no module-level state), so a map's cost map and MuJoCo world are built once
  per worker and (map, its scenario ``map_edit``, cost map / world parameters, physics timestep).
- Results are appended to the JSONL file as each future finishes and flushed at
  once. The first line is a header ``{"batch_header": {"scenario_set_key": ...}}``
  (:func:`gpp_sim.experiments.scenarios.scenario_set_key`); ``resume`` refuses a file whose
  key differs and runs only the scenario ids not yet in it, so no id is ever
  written twice.
- Per-scenario ``timeout`` (wall seconds of the run, not counting the one-off
  world build): the simulation loop checks it at the control rate and stops
  with an error row (``error_type: "timeout"``). A task stuck where it cannot
  check (e.g. inside a planner) is cut off by the client ``timeout + hard_grace``
  seconds after the task started (grace default max(10 s, timeout)): its worker
  is paused, its future cancelled, an error row written and the worker restarted.
- A lost worker's tasks are rescheduled by Dask on the remaining or restarted
  workers; a scenario that kills its worker more than ``allowed_failures`` times
  (the scheduler's ``distributed.scheduler.allowed-failures``, set for the local
  cluster; a remote scheduler keeps its own) ends as an error row
  (``error_type: "worker_lost"``). The local cluster also sets
  ``worker-saturation: 1.0`` so that a worker holds only the task it runs: Dask
  counts a death against every task the worker held. Set both on a remote
  scheduler for the same behaviour. Task ``retries`` stay 0: a task returns its
  exceptions as rows, so only worker loss is worth retrying, and Dask does that.
- A stop request (SIGINT / SIGTERM in the CLI) cancels the remaining futures;
  every finished row is already on disk.

Row keys: ``scenario_id, map, planner, start, goal``, the ``run`` keys of
DESIGN.md (``status`` etc.; null in error rows), ``error`` (null or text),
``error_type`` (null, ``exception``, ``timeout`` or ``worker_lost``), ``metric`` (only for
scenarios with a ``metric``: the BARN challenge's episode and score, :mod:`gpp_sim.experiments.barn`; an
error row scores 0) and ``batch`` (worker address, world-cache hit, task and run wall times, the run's
process CPU time, start and end epoch times; timing data that differs between
runs by nature).
"""

from __future__ import annotations

import json
import logging
import math
import os
import queue
import signal
import socket
import statistics
import threading
import time
import traceback
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import ConfigError, GppSimError
from ..metrics import INTIMATE_SPACE_M, METRIC_NAMES, PERSONAL_SPACE_M
from .scenarios import Scenario, scenario_set_key

HEADER_KEY = "batch_header"
FORMAT_VERSION = 1
START_TOPIC = "gpp-sim-batch-start"
#: Run keys copied from RunResult.to_json() into every row (null in error rows).
RUN_KEYS = ("status", "controller", "collisions", "sim_time_s", "wall_time_s", "real_time_factor", "planning_time_s",
            "planning_time_total_s", "plans",
            "path_length_m", "travelled_m", "final_position_error_m", "final_yaw_error_rad", "min_clearance_m",
            "replans", "recoveries", "collided_with", "min_actor_distance_m", "cross_track_error_median_m", "cross_track_error_p95_m", "physics_steps", "message", "metrics")
#: Keys whose values are wall-clock measurements (differ from run to run by nature).
TIMING_KEYS = ("wall_time_s", "real_time_factor", "planning_time_s", "planning_time_total_s", "batch")
STATUSES = ("arrived", "collision", "timeout", "no_plan", "stuck", "error")
#: crowd-navigation metrics whose summary mean is over the successful runs only, as crowd-navigation
#: tables report navigation time and path length; every other one is over the runs that ran
SUCCESS_ONLY_METRICS = ("time_to_goal_s", "travelled_m")
WORKER_CACHE_ATTR = "gpp_sim_world_cache"


# --------------------------------------------------------------------------- worker side

class ScenarioTimeout(GppSimError):
    """A scenario ran past its per-scenario wall-clock limit."""


def world_key(map_path: str, params: Mapping[str, Any], physics_timestep: float | None, map_edit=None) -> tuple:
    """Cache key of a SimWorld: the map (and its scenario edit) and only the parameters that shape the
    cost map or world."""
    from ..map.costmap import CostmapParams
    from ..world.physics_pool import PoolParams
    from ..world.scene import WorldParams

    names = {f.name for f in fields(CostmapParams)} | {f.name for f in fields(WorldParams)} | {
        f.name for f in fields(PoolParams)}
    shaping = tuple(sorted((k, repr(v)) for k, v in params.items() if k in names))
    return (str(map_path), shaping, physics_timestep) + ((map_edit,) if map_edit is not None else ())


class WorldCache:
    """SimWorlds by :func:`world_key`, least recently used dropped beyond ``max_worlds``."""

    def __init__(self, *, max_worlds: int = 16):
        self.max_worlds = int(max_worlds)
        self._worlds: OrderedDict[tuple, Any] = OrderedDict()
        self.builds = 0
        self.warmed: set[str] = set()  # planners already run once in this process (numba caches loaded)

    def get(self, map_path: str, params: Mapping[str, Any], physics_timestep: float | None,
            map_edit=None) -> tuple[Any, bool]:
        """The world for this map (edited by a scenario's ``map_edit``) and parameters, and whether it
        was already built."""
        from ..sim import SimWorld

        key = world_key(map_path, params, physics_timestep, map_edit)
        world = self._worlds.get(key)
        if world is not None:
            self._worlds.move_to_end(key)
            return world, True
        world = SimWorld.from_map(map_path, params, physics_timestep=physics_timestep, map_edit=map_edit)
        self.builds += 1
        self._worlds[key] = world
        while len(self._worlds) > self.max_worlds:
            self._worlds.popitem(last=False)
        return world, False


def worker_cache() -> WorldCache | None:
    """The WorldCache held on this process's Dask worker, created on first use; None off a worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    cache = getattr(worker, WORKER_CACHE_ATTR, None)
    if cache is None:
        cache = WorldCache()
        setattr(worker, WORKER_CACHE_ATTR, cache)
    return cache


#: the row's ``trajectory``: the run's (x, y) simplified to this many metres, at most this many points
TRAJECTORY_TOLERANCE_M = 0.02
TRAJECTORY_MAX_POINTS = 400


def thinned_trajectory(traj, *, tolerance: float = TRAJECTORY_TOLERANCE_M,
                       max_points: int = TRAJECTORY_MAX_POINTS) -> list[list[float]]:
    """The (x, y) of a run's ``t, x, y, yaw`` trajectory, Ramer-Douglas-Peucker simplified to
    ``tolerance`` and thinned to ``max_points``, in millimetres: small enough for a JSONL row,
    close enough to draw the path the robot took (``batch --png``)."""
    import numpy as np

    from ..observers.video import simplify_polyline, thin_polyline

    a = np.asarray(traj, dtype=np.float64)
    if a.ndim != 2 or len(a) == 0:
        return []
    xy = thin_polyline(simplify_polyline(a[:, 1:3], tolerance), max_points - 1)
    return np.round(xy, 3).tolist()


def _base_row(s: Scenario, planner: str) -> dict[str, Any]:
    return {"scenario_id": s.id, "map": s.map, "planner": planner, "start": list(s.start), "goal": list(s.goal),
            "obstacles": [o.to_json() for o in s.obstacles]}


def error_row(s: Scenario, error: str, error_type: str, *, planner: str | None = None,
              batch: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A row for a scenario that did not produce a run result."""
    row = _base_row(s, planner or str(s.params.get("planner") or s.planner))
    row.update({k: None for k in RUN_KEYS})
    row.update(config=None, parameter_warnings=None)      # the parameters may be what failed
    row["status"] = "error"
    row["message"] = error
    if s.metric is not None:  # a run that did not happen scores 0 in the challenge
        row["metric"] = s.metric.failed("error")
    row.update(error=error, error_type=error_type, batch=dict(batch or {}))
    return row


def run_scenario(s: Scenario, *, timeout: float | None = None, cache: WorldCache | None = None) -> dict[str, Any]:
    """:func:`_run_scenario` with parameter warnings printed as one line each, naming the scenario
    (a worker process has no CLI to format them)."""
    from ..config import one_line_warnings

    with one_line_warnings(f"gpp-sim batch: scenario {s.id}"):
        return _run_scenario(s, timeout=timeout, cache=cache)


def _run_scenario(s: Scenario, *, timeout: float | None = None, cache: WorldCache | None = None) -> dict[str, Any]:
    """Run one scenario in this process and return its row; every failure becomes an error row.

    Parameters map to the simulator as in ``gpp-sim run``: the scenario's
    ``params`` are read once (``param_tree.config_from_mapping``) into the typed
    objects of the cost map, world, SimParams, planner and controller;
    ``params.planner`` overrides ``planner``.
    """
    t0 = time.perf_counter()
    info: dict[str, Any] = {"worker": _worker_name(), "world_cached": None, "task_s": None, "run_s": None,
                            "t_start": time.time()}
    params = dict(s.params)
    planner = str(params.pop("planner", None) or s.planner)
    try:
        from ..episode import setup
        from ..observers.adapters import ProgressObserver
        from ..nav.param_tree import config_from_mapping

        config = config_from_mapping({"planner": planner, **params}, source=f"scenario {s.id} params")
        cache = cache if cache is not None else (worker_cache() or WorldCache(max_worlds=1))
        base, hit = cache.get(s.map, params, config.sim.physics_timestep, s.map_edit)
        info["world_cached"] = hit
        run_setup = setup(s, config, world=base)      # the scenario's things, poses checked, NavFn's goal
        goal = run_setup.goal
        if planner not in cache.warmed:
            _warm_up(planner, run_setup.world, s)
            cache.warmed.add(planner)
        observers = []
        if timeout is not None:  # counted from here: a world is built once per worker and map
            deadline = time.perf_counter() + float(timeout)

            def on_progress(_t: float, _remaining: float) -> None:
                if time.perf_counter() > deadline:
                    raise ScenarioTimeout(f"exceeded the per-scenario timeout of {timeout:g} s (wall clock)")

            observers.append(ProgressObserver(on_progress))
        t_run, cpu_run = time.perf_counter(), time.process_time()
        result = run_setup.episode(observers=observers).run(s.start, goal)
        info["run_s"] = time.perf_counter() - t_run
        info["run_cpu_s"] = time.process_time() - cpu_run
    except ScenarioTimeout as exc:
        info["task_s"] = time.perf_counter() - t0
        return error_row(s, str(exc), "timeout", planner=planner, batch=info)
    except Exception as exc:  # noqa: BLE001 - a scenario's failure must not stop the sweep
        info["task_s"] = time.perf_counter() - t0
        text = str(exc) if isinstance(exc, GppSimError) else f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, GppSimError):
            tb = traceback.extract_tb(exc.__traceback__)
            if tb:
                text += f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})"
        return error_row(s, text or type(exc).__name__, "exception", planner=planner, batch=info)
    row = _base_row(s, planner)
    row["planned_goal"] = list(goal)
    res = result.to_json()
    row.update({k: res.get(k) for k in RUN_KEYS})
    row.update(config=dict(config.config), parameter_warnings=list(config.parameter_warnings))
    row["trajectory"] = thinned_trajectory(result.trajectory)
    if s.metric is not None:  # the challenge's own episode and score, from the trajectory
        row["metric"] = s.metric.of_run(result, s.start, s.goal)
    row.update(error=None, error_type=None)
    info["task_s"] = time.perf_counter() - t0
    info["t_end"] = time.time()
    row["batch"] = info
    return row


def _warm_up(planner: str, world, s: Scenario) -> None:
    """Plan once, untimed, so that the run's planning time does not include loading the
    planner's numba kernels from the cache (a one-off cost per process). Failures are left
    for the real run to report."""
    from ..planner import make_planner

    try:
        make_planner(planner).plan(world.costmap, start=s.start, goal=s.goal)
    except Exception:  # noqa: BLE001
        pass


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"local:{socket.gethostname()}:{os.getpid()}"


def run_scenario_task(s: Scenario, timeout: float | None = None,
                      task: Callable[..., dict[str, Any]] | None = None) -> dict[str, Any]:
    """The Dask task: announce the start (for the client's hard deadline), then run the scenario
    (with :func:`run_scenario`, or ``task(s, timeout)`` where a caller substitutes its own)."""
    try:
        from distributed import get_worker

        w = get_worker()
        w.log_event(START_TOPIC, {"id": s.id, "worker": str(w.address)})
    except (ImportError, ValueError):
        pass
    if task is not None:
        return task(s, timeout)
    return run_scenario(s, timeout=timeout)


def with_absolute_maps(scenarios: Iterable[Scenario]) -> list[Scenario]:
    """The scenarios with absolute map paths: the scenario-set key and the rows then do not depend
    on the working directory or on how the scenario file was named, and workers on a shared file
    system find the maps."""
    import dataclasses

    return [dataclasses.replace(s, map=os.path.abspath(s.map)) for s in scenarios]


# --------------------------------------------------------------------------- results file

def _json_line(obj: Mapping[str, Any]) -> str:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(dict(obj)), allow_nan=False, separators=(",", ":")) + "\n"


@dataclass
class ResultsFile:
    """The JSONL results file: a header line, then one row per finished scenario.

    ``open_for(scenarios, resume=...)`` validates an existing file and reads its
    rows; nothing is written until :meth:`begin` (or the first row): without ``resume`` a non-empty file is refused (so no rows are
    overwritten by mistake); with ``resume`` its header key must match the
    scenario set. A trailing partial line (a writer killed mid-line) is cut off
    on resume, and that scenario runs again.
    """

    path: Path
    key: str
    rows: dict[str, dict[str, Any]] = field(default_factory=dict)
    _fh: Any = None
    _header: dict[str, Any] | None = None
    _resume_end: int | None = None

    @classmethod
    def read(cls, path: str | os.PathLike) -> tuple[dict[str, Any] | None, list[dict[str, Any]], int]:
        """(header, rows, byte length of the complete lines) of an existing results file."""
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read results file ({exc.strerror or exc})") from None
        end = data.rfind(b"\n") + 1
        header, rows = None, []
        for n, line in enumerate(data[:end].splitlines(), 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                raise ConfigError(f"{p}: line {n} is not JSON; not a gpp-sim batch results file") from None
            if not isinstance(obj, dict):
                raise ConfigError(f"{p}: line {n} is not a JSON object; not a gpp-sim batch results file")
            if HEADER_KEY in obj:
                if header is not None or rows:
                    raise ConfigError(f"{p}: line {n}: a second batch header; the file mixes two sweeps")
                header = obj[HEADER_KEY]
            elif "scenario_id" in obj:
                rows.append(obj)
            else:
                raise ConfigError(f"{p}: line {n} has neither 'batch_header' nor 'scenario_id'")
        return header, rows, end

    @classmethod
    def open_for(cls, path: str | os.PathLike, scenarios: Sequence[Scenario], *, resume: bool,
                 source: str = "") -> "ResultsFile":
        p = Path(path)
        key = scenario_set_key(scenarios)
        if p.is_dir():
            raise ConfigError(f"--out {p} is a folder; give a file name")
        if not p.parent.exists():
            raise ConfigError(f"--out {p}: folder {p.parent} does not exist")
        exists = p.exists() and p.stat().st_size > 0
        out = cls(p, key)
        if exists and not resume:
            raise ConfigError(f"{p} already holds results; pass --resume to continue that sweep, "
                              "or choose another --out")
        if exists:
            header, rows, end = cls.read(p)
            if header is None:
                raise ConfigError(f"{p}: no batch header line; not a gpp-sim batch results file")
            if header.get("scenario_set_key") != key:
                raise ConfigError(f"{p} holds results of another scenario set (key {header.get('scenario_set_key')!r}, "
                                  f"{source or 'these scenarios'} have {key!r}); give a new --out or the "
                                  "scenario file it was made from")
            ids = {s.id for s in scenarios}
            for r in rows:
                if r["scenario_id"] in ids:
                    out.rows.setdefault(r["scenario_id"], r)
            out._resume_end = end
        else:
            out._header = {"format": FORMAT_VERSION, "scenario_set_key": key, "scenarios": len(scenarios),
                           "source": source}
        return out

    def begin(self) -> None:
        """Start writing: create the file with its header, or reopen it for appending.

        Kept apart from :meth:`open_for` so that a sweep that cannot start (e.g. an
        unreachable scheduler) leaves no file behind and an existing one untouched.
        """
        if self._fh is not None:
            return
        if self._header is not None:
            self._fh = open(self.path, "w", encoding="utf-8")
            self._fh.write(_json_line({HEADER_KEY: {**self._header,
                                                    "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}}))
            self._fh.flush()
            self._header = None
            return
        if self._resume_end is not None and self._resume_end < self.path.stat().st_size:
            with open(self.path, "r+b") as fh:  # drop the partial last line
                fh.truncate(self._resume_end)
        self._fh = open(self.path, "a", encoding="utf-8")

    def append(self, row: Mapping[str, Any]) -> bool:
        """Write one row (and flush); False if that scenario id is already in the file."""
        sid = row["scenario_id"]
        if sid in self.rows:
            return False
        self.begin()
        self._fh.write(_json_line(row))
        self._fh.flush()
        self.rows[sid] = dict(row)
        return True

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


# --------------------------------------------------------------------------- Dask client

class LocalWorkerSetup(WorkerPlugin):
    """Local worker processes ignore SIGINT: a Ctrl-C on the terminal reaches the whole process
    group, and only the client should react to it (stop, keep rows, close the cluster)."""

    name = "gpp-sim-local-worker-setup"

    def setup(self, worker) -> None:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread of that process: nothing to do
            pass


@contextmanager
def dask_client(*, workers: int | None = None, scheduler: str | None = None, connect_timeout: float = 5.0,
                allowed_failures: int = 2) -> Iterator[Any]:
    """A ``distributed.Client``: on a new loopback LocalCluster of ``workers`` single-threaded
    processes, or connected to ``scheduler`` (failing within ``connect_timeout`` s)."""
    import dask
    import distributed

    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=connect_timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler} within {connect_timeout:g} s "
                              f"({why[:160]})") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = int(workers or os.cpu_count() or 1)
    if n < 1:
        raise ConfigError(f"--workers must be >= 1, got {n}")
    # worker-saturation 1.0: a single-threaded worker holds only the task it runs, so a
    # scenario that kills its worker takes no queued bystander down with it (each death
    # counts against every task the worker held).
    with dask.config.set({"distributed.scheduler.allowed-failures": int(allowed_failures),
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.daemon": False,
                          "distributed.admin.system-monitor.gil.enabled": False}):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                           dashboard_address=None, silence_logs=logging.CRITICAL)
        try:
            client = distributed.Client(cluster, set_as_default=False)
            try:
                client.register_plugin(LocalWorkerSetup())
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


# --------------------------------------------------------------------------- sweep

class StopFlag:
    """Set (e.g. from a signal handler) to stop a sweep after the rows already finished."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def set(self) -> None:
        self._event.set()

    @property
    def requested(self) -> bool:
        return self._event.is_set()


@dataclass
class SweepReport:
    """What a sweep did: rows written now, already present, left undone."""

    total: int
    already: int
    written: int = 0
    errors: int = 0
    not_run: int = 0
    interrupted: bool = False
    lost: str | None = None
    elapsed_s: float = 0.0


def run_sweep(client, scenarios: Sequence[Scenario], results: ResultsFile, *, timeout: float | None = None,
              hard_grace: float | None = None, stop: StopFlag | None = None,
              task: Callable[..., dict[str, Any]] | None = None, limit: int | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepReport:
    """Run every scenario not yet in ``results`` on ``client``'s workers, appending rows as they finish.

    ``limit`` stops after that many new rows (the rest stay undone, for --resume);
    ``task(scenario, timeout) -> row`` replaces :func:`run_scenario` on the workers.
    ``hard_grace`` (default max(10 s, timeout)) is how long past ``timeout`` the
    client waits for a task that has not stopped by itself.
    """
    from distributed import KilledWorker

    stop = stop or StopFlag()
    todo = [s for s in scenarios if s.id not in results.rows]
    report = SweepReport(total=len(scenarios), already=len(scenarios) - len(todo))
    if limit is not None:
        todo = todo[:max(0, int(limit))]
    t0 = time.perf_counter()
    results.begin()
    if not todo:
        return report
    grace = hard_grace if hard_grace is not None else (max(10.0, float(timeout)) if timeout else None)
    started: dict[str, tuple[float, str]] = {}

    def on_start(event) -> None:
        _, msg = event
        if isinstance(msg, dict) and "id" in msg:
            started.setdefault(msg["id"], (time.monotonic(), str(msg.get("worker"))))

    if timeout is not None:
        client.subscribe_topic(START_TOPIC, on_start)
    done_q: queue.Queue = queue.Queue()
    token = f"{os.getpid():x}{time.time_ns() & 0xFFFFFFFF:08x}"
    keys = [f"gpp-sim-scenario-{token}-{i}" for i in range(len(todo))]
    futures = client.map(run_scenario_task, todo, [timeout] * len(todo), [task] * len(todo), key=keys,
                         pure=False, retries=0)
    by_key = {f.key: (f, s) for f, s in zip(futures, todo)}
    pending = set(by_key)
    for f in futures:
        f.add_done_callback(done_q.put)

    def emit(row: dict[str, Any]) -> None:
        if results.append(row):
            report.written += 1
            report.errors += row.get("error") is not None
            if on_row is not None:
                on_row(row)

    try:
        while pending:
            if stop.requested:
                report.interrupted = True
                break
            try:
                fut = done_q.get(timeout=0.2)
            except queue.Empty:
                if grace is not None:
                    _enforce_hard_deadline(client, by_key, pending, started, float(timeout) + grace, emit)
                continue
            if fut.key not in pending:
                continue
            pending.discard(fut.key)
            s = by_key[fut.key][1]
            if fut.status == "finished":
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. a result that cannot be deserialised
                    row = error_row(s, f"{type(exc).__name__}: {exc}", "exception")
                emit(row)
            elif fut.status == "error":
                exc = fut.exception()
                if isinstance(exc, KilledWorker):
                    emit(error_row(s, "its worker process died while running it, every time it was tried "
                                      "(crash or out of memory)", "worker_lost"))
                else:
                    emit(error_row(s, f"{type(exc).__name__}: {exc}", "exception"))
            elif fut.status in ("pending", "lost"):
                # finished, then its result died with its worker before we fetched it:
                # Dask recomputes it; wait for it again
                pending.add(fut.key)
                fut.add_done_callback(done_q.put)
                continue
            else:  # cancelled by someone else: the scheduler or the connection went away
                report.lost = report.lost or f"lost contact with the Dask scheduler ({fut.status})"
                pending.add(fut.key)
                break
            by_key.pop(fut.key, None)
            if limit is not None and report.written >= limit:
                break
    finally:
        left = [by_key[k][0] for k in pending if k in by_key]
        if left:
            try:
                client.cancel(left, force=True)
            except Exception:  # noqa: BLE001 - the connection may be gone already
                pass
        if timeout is not None:
            try:
                client.unsubscribe_topic(START_TOPIC)
            except Exception:  # noqa: BLE001
                pass
        report.elapsed_s = time.perf_counter() - t0
        report.not_run = len(scenarios) - report.already - report.written
    return report


def _pause_worker(dask_worker) -> None:
    """Run on a worker's event loop (``client.run``): take no new tasks (its thread is stuck)."""
    from distributed.core import Status

    manager = getattr(dask_worker, "memory_manager", None)
    if manager is not None:  # else the memory monitor resumes it within 0.1 s
        manager.memory_pause_fraction = False
    dask_worker.status = Status.paused


def _enforce_hard_deadline(client, by_key, pending, started, limit_s: float, emit) -> None:
    """Cut off tasks running longer than ``limit_s`` since their start event.

    The worker is paused first (so the scheduler sends it no bystander task once the
    stuck one is cancelled; a worker's death counts against every task it holds),
    then the future is cancelled, the error row written and the worker restarted to
    free its stuck thread.
    """
    now = time.monotonic()
    stale = []
    for k in list(pending):
        s = by_key[k][1]
        st = started.get(s.id)
        if st is not None and now - st[0] > limit_s:
            stale.append((k, s, st[1]))
    for k, s, worker in stale:
        fut = by_key[k][0]
        pending.discard(k)
        by_key.pop(k, None)
        try:
            # bounded: a worker whose stuck task holds the GIL cannot answer (its nanny still restarts it)
            pause = threading.Thread(target=client.run, args=(_pause_worker,),
                                     kwargs={"workers": [worker], "on_error": "ignore"}, daemon=True)
            pause.start()
            pause.join(2.0)
            until = time.monotonic() + 2.0  # the scheduler hears of the pause on another stream
            while time.monotonic() < until:
                info = client.scheduler_info(n_workers=-1)["workers"].get(worker)
                if info is None or info.get("status") == "paused":
                    break
                time.sleep(0.01)
        except Exception:  # noqa: BLE001 - the worker may be gone already
            pass
        client.cancel([fut], force=True)
        emit(error_row(s, f"did not stop within {limit_s:g} s (timeout plus grace); cancelled and its worker "
                          "restarted", "timeout", batch={"worker": worker}))
        try:
            client.restart_workers([worker], raise_for_error=False)
        except Exception:  # noqa: BLE001 - a worker that cannot restart is dropped by the scheduler
            pass


# --------------------------------------------------------------------------- summary

def _stats(values: Iterable[float | None]) -> dict[str, float | None]:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return {"mean": None, "median": None, "min": None, "max": None}
    return {"mean": statistics.fmean(v), "median": statistics.median(v), "min": min(v), "max": max(v)}


def summarize_rows(rows: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Rates of each status and metric statistics, overall, per map and per planner.

    Traversal time (``sim_time_s``) and travelled distance are over arrived runs;
    path length and PT over runs that planned; clearance over runs that moved.
    ``metrics``: per crowd-navigation metric (run.json ``metrics``) its mean, over the runs
    that ran (rows with metrics; booleans count as 0 / 1, so a mean is a rate) or, for
    :data:`SUCCESS_ONLY_METRICS`, over the successful ones; ``n`` runs had a value (person
    metrics are null in runs without a person), ``over`` says which runs.
    """
    rows = list(rows)

    def group(rs: list[Mapping[str, Any]]) -> dict[str, Any]:
        n = len(rs)
        counts = {st: sum(1 for r in rs if r.get("status") == st) for st in STATUSES}
        other = n - sum(counts.values())
        arrived = [r for r in rs if r.get("status") == "arrived"]
        planned = [r for r in rs if r.get("status") not in ("no_plan", "error")]
        return {
            "n": n,
            "rates": {f"{st}_rate": (counts[st] / n if n else None) for st in STATUSES},
            "counts": {**counts, **({"other": other} if other else {})},
            "traversal_time_s": _stats(r.get("sim_time_s") for r in arrived),
            "travelled_m": _stats(r.get("travelled_m") for r in arrived),
            "path_length_m": _stats(r.get("path_length_m") for r in planned),
            "min_clearance_m": _stats(r.get("min_clearance_m") for r in planned),
            "planning_time_s": _stats(r.get("planning_time_s") for r in planned),
            # the BARN challenge's score, over the runs whose scenario has a metric (gpp_sim.experiments.barn)
            "barn_score": _stats(r["metric"]["score"] for r in rs if r.get("metric")),
            "metrics": _metric_means([r["metrics"] for r in rs if isinstance(r.get("metrics"), Mapping)]),
        }

    def by(key: Callable[[Mapping[str, Any]], str]) -> dict[str, Any]:
        groups: dict[str, list] = {}
        for r in rows:
            groups.setdefault(key(r), []).append(r)
        return {k: group(v) for k, v in sorted(groups.items())}

    return {"overall": group(rows),
            "per_map": by(lambda r: Path(str(r.get("map"))).stem),
            "per_planner": by(lambda r: str(r.get("planner")))}


def _metric_means(ran: list[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Mean of each crowd-navigation metric (see :func:`summarize_rows`)."""
    wins = [m for m in ran if m.get("success")]
    out = {}
    for name in METRIC_NAMES:
        over = "successes" if name in SUCCESS_ONLY_METRICS else "runs"
        v = [float(m[name]) for m in (wins if over == "successes" else ran)
             if m.get(name) is not None and math.isfinite(float(m[name]))]
        out[name] = {"mean": statistics.fmean(v) if v else None, "n": len(v), "over": over}
    return out


_SCORE_COLUMN = ("BARN score (mean)", lambda g: _num(g["barn_score"]["mean"], 4))
_COLUMNS = (("n", lambda g: f"{g['n']}"),
            ("success", lambda g: _pct(g["rates"]["arrived_rate"])),
            ("collision", lambda g: _pct(g["rates"]["collision_rate"])),
            ("timeout", lambda g: _pct(g["rates"]["timeout_rate"])),
            ("no plan", lambda g: _pct(g["rates"]["no_plan_rate"])),
            ("stuck", lambda g: _pct(g["rates"]["stuck_rate"])),
            ("error", lambda g: _pct(g["rates"]["error_rate"])),
            ("time s (mean)", lambda g: _num(g["traversal_time_s"]["mean"], 1)),
            ("path m (mean)", lambda g: _num(g["path_length_m"]["mean"], 2)),
            ("clearance m (min / mean)", lambda g: f"{_num(g['min_clearance_m']['min'], 3)} / "
                                                   f"{_num(g['min_clearance_m']['mean'], 3)}"),
            ("PT ms (median)", lambda g: _num(None if g["planning_time_s"]["median"] is None
                                              else 1e3 * g["planning_time_s"]["median"], 1)))


def _metric(name: str, digits: int, *, pct: bool = False) -> Callable[[Mapping[str, Any]], str]:
    def cell(g: Mapping[str, Any]) -> str:
        v = g["metrics"][name]["mean"]
        return _pct(v) if pct else _num(v, digits)
    return cell


#: the crowd-navigation table: (column, cell); * marks the success-only means
_METRIC_COLUMNS = (("runs", lambda g: f"{g['metrics']['success']['n']}"),
                   ("success", _metric("success", 0, pct=True)),
                   ("collision", _metric("collision", 0, pct=True)),
                   ("timeout", _metric("timeout", 0, pct=True)),
                   ("time to goal s*", _metric("time_to_goal_s", 1)),
                   ("travelled m*", _metric("travelled_m", 2)),
                   ("SPL", _metric("spl", 3)),
                   ("min person m", _metric("min_person_distance_m", 3)),
                   ("mean person m", _metric("mean_person_distance_m", 3)),
                   ("intimate time", _metric("intimate_space_time_fraction", 0, pct=True)),
                   ("personal time", _metric("personal_space_time_fraction", 0, pct=True)),
                   ("robot-on-person", _metric("robot_on_person_collisions", 0, pct=True)),
                   ("person-on-robot", _metric("person_on_robot_collisions", 0, pct=True)),
                   ("not moving s", _metric("time_not_moving_s", 1)),
                   ("jerk lin m/s^3", _metric("jerk_linear_mean", 3)),
                   ("jerk ang rad/s^3", _metric("jerk_angular_mean", 3)))


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f}%"


def _num(v: float | None, digits: int) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _columns(summary: Mapping[str, Any]) -> tuple:
    """The table's columns: the BARN score only where some run has one."""
    scored = (summary["overall"].get("barn_score") or {}).get("mean") is not None
    return _COLUMNS + ((_SCORE_COLUMN,) if scored else ())


def _table_rows(summary: Mapping[str, Any], cols: tuple | None = None) -> list[tuple[str, str, list[str]]]:
    cols = _columns(summary) if cols is None else cols
    out = [("all", "all", [fn(summary["overall"]) for _, fn in cols])]
    for kind, label in (("per_map", "map"), ("per_planner", "planner")):
        for name, g in summary[kind].items():
            out.append((label, name, [fn(g) for _, fn in cols]))
    return out


def summary_text(summary: Mapping[str, Any]) -> str:
    """Plain-text table (for the terminal)."""
    head = ["group", "name"] + [c for c, _ in _columns(summary)]
    body = [[kind, name, *cells] for kind, name, cells in _table_rows(summary)]
    widths = [max(len(str(r[i])) for r in [head] + body) for i in range(len(head))]
    fmt = lambda r: "  ".join(str(c).ljust(w) if i < 2 else str(c).rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
    return "\n".join([fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in body])


def summary_markdown(summary: Mapping[str, Any], *, title: str = "Batch summary") -> str:
    """Markdown table: overall, per map, per planner."""
    head = ["group", "name"] + [c for c, _ in _columns(summary)]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for kind, name, cells in _table_rows(summary):
        lines.append("| " + " | ".join([kind, name, *cells]) + " |")
    lines.append("")
    lines.append("Success = arrived; time, travelled over arrived runs; path length, clearance, PT over runs "
                 "that planned; error = the scenario raised, hung past --timeout or crashed its worker.")
    if (summary["overall"].get("metrics") or {}).get("success", {}).get("n"):
        head = ["group", "name"] + [c for c, _ in _METRIC_COLUMNS]
        lines += ["", "#### Crowd-navigation metrics (means)", "", "| " + " | ".join(head) + " |",
                  "|" + "---|" * len(head)]
        for kind, name, cells in _table_rows(summary, _METRIC_COLUMNS):
            lines.append("| " + " | ".join([kind, name, *cells]) + " |")
        lines += ["", "Means over the runs that ran (rows with metrics; rates for success, collision, timeout "
                      "and the two contact counts); * over successful runs only; person distances and time "
                      f"fractions over runs with a person (disc to footprint; intimate < {INTIMATE_SPACE_M:g} m, "
                      f"personal {INTIMATE_SPACE_M:g}-{PERSONAL_SPACE_M:g} m); definitions in gpp_sim/metrics.py."]
    return "\n".join(lines) + "\n"
