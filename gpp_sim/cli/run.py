"""``gpp-sim run``: one closed-loop navigation run in MuJoCo.

With no arguments it runs the project's default scenario (the first entry of
``maps/scenarios.yaml``, on the hospital-like map) and writes ``run.json``,
``run.rrd`` and ``run.mp4`` to ``gpp_sim_runs/<scenario id>/``, which it prints.

Output files are written under ``<name>.in-progress<suffix>`` beside their final names and
moved into place together when the run ends, so a folder never mixes one run's JSON with
another's video. A run cut short (Ctrl-C, an error) keeps what it wrote as
``<name>.partial<suffix>``; a run refused before driving leaves no folder it created.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from ..errors import ConfigError, InputError
from ..resources import maps_dir
from ..experiments.scenarios import Scenario, load_scenarios
from .common import check_controller_name, check_planner_name, load_cli_config, one_of, output_path, planner_names, resolve_map_arg, say

DEFAULT_OUT = Path("gpp_sim_runs")
HELP = ("closed-loop run in MuJoCo: plan, follow with Regulated Pure Pursuit (or the --params file's "
        "FollowPath: DWB), check arrival")


def add_parser(sub) -> None:
    p = sub.add_parser("run", help=HELP, description=HELP + ". With no arguments: the default scenario, "
                       "outputs (run.json, run.rrd, run.mp4) in a folder it prints.")
    p.add_argument("--map", help="ROS map YAML, MovingAI .map, or a project map name")
    p.add_argument("--start", nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad; yaw default 0)")
    p.add_argument("--goal", nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad; yaw default 0)")
    p.add_argument("--scenario", help="scenario YAML (runs the entry chosen by --id, else the first)")
    p.add_argument("--id", help="scenario id within --scenario")
    p.add_argument("--planner", help=f"planner name ({planner_names()})")
    p.add_argument("--controller", help="controller: rpp, dwb or mppi (default: the file's FollowPath plugin, else rpp)")
    p.add_argument("--params", help="parameter YAML: a Nav2 nav2_params.yaml (controller_server, planner_server, "
                                    "global_costmap, ...) or a flat mapping of parameter names")
    p.add_argument("--rrd", help="write a rerun recording here (open it with: rerun FILE.rrd)")
    p.add_argument("--rerun-connect", metavar="ADDRESS", help="stream to a running rerun viewer (gRPC URL)")
    p.add_argument("--video", help="write an MP4 here")
    p.add_argument("--camera", default="both", help="video camera: both (chase and overview side by side, "
                                                    "the default), tracking (chase) or overview")
    p.add_argument("--json", help="write the run result as JSON here ('-' for stdout: only the JSON there)")
    p.add_argument("--out-dir", help="folder for the default outputs when no output option is given")
    p.add_argument("--max-time", type=float, help="simulated-time limit in seconds")
    p.add_argument("--resolution", type=float, help="cell size of a MovingAI .map in metres (default 1)")
    p.add_argument("--seed", type=int, help="seed of the sensor noise (default 0)")
    p.add_argument("--odometry", action="store_true", help="localise by wheel odometry instead of ground truth")
    p.set_defaults(execute=execute)


def _pose(values, name: str) -> tuple[float, float, float]:
    if len(values) not in (2, 3):
        raise ConfigError(f"--{name} takes X Y [YAW], got {len(values)} numbers")
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"--{name} {values} must be finite numbers")
    return (values[0], values[1], values[2] if len(values) == 3 else 0.0)


def _scenario(args) -> Scenario:
    explicit = args.map or args.start or args.goal
    if args.scenario and explicit:
        raise ConfigError("give either --scenario FILE or --map/--start/--goal, not both")
    if explicit:
        if not (args.map and args.start and args.goal):
            raise ConfigError("--map, --start X Y [YAW] and --goal X Y [YAW] go together")
        start, goal = _pose(args.start, "start"), _pose(args.goal, "goal")
        path = resolve_map_arg(args.map)
        return Scenario(f"{Path(path).stem}-run", str(path), start, goal)
    file = Path(args.scenario) if args.scenario else maps_dir() / "scenarios.yaml"
    scenarios = load_scenarios(file)
    if not scenarios:
        raise ConfigError(f"{file}: holds no scenario")
    if args.id is None:
        return scenarios[0]
    for s in scenarios:
        if s.id == args.id:
            return s
    raise ConfigError(f"{file}: no scenario with id {args.id!r} (ids: {', '.join(s.id for s in scenarios[:8])}...)")


def _make_folder(folder: Path) -> list[Path]:
    """Create ``folder`` (and missing parents); the folders created, deepest first."""
    from ..config import file_in_the_way

    blocker = file_in_the_way(folder)
    if blocker is not None:
        raise ConfigError(f"cannot create output folder {folder}: {blocker} is a file, not a folder")
    missing = [a for a in (folder, *folder.parents) if not a.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create output folder {folder} ({exc.strerror or exc})") from None
    return missing


def _remove_folders(created: list[Path]) -> None:
    """Remove the folders this run created, deepest first, while they are empty."""
    for folder in created:
        try:
            folder.rmdir()
        except OSError:
            return


def staged_name(path: Path, tag: str) -> Path:
    """``run.mp4`` -> ``run.<tag>.mp4`` (the suffix kept: ffmpeg and rerun choose by it)."""
    return path.with_name(f"{path.stem}.{tag}{path.suffix}")


class StagedOutputs:
    """Output files written under in-progress names, moved into place together by :meth:`commit`
    or kept under ``.partial`` names by :meth:`keep_partial`."""

    def __init__(self, finals):
        self.pairs = [(Path(f), staged_name(Path(f), "in-progress")) for f in finals if f and f != "-"]

    def staged(self, final) -> str | None:
        if not final or final == "-":
            return final
        return str(next(tmp for f, tmp in self.pairs if f == Path(final)))

    def commit(self) -> None:
        """Move every file into place; a final name this run did not write (its writer failed, and
        said so) loses the previous run's file rather than keep it beside this run's."""
        for final, tmp in self.pairs:
            if tmp.exists():
                os.replace(tmp, final)
            else:
                final.unlink(missing_ok=True)

    def discard(self) -> None:
        """Remove the in-progress files of a run that never started driving."""
        for _final, tmp in self.pairs:
            tmp.unlink(missing_ok=True)

    def keep_partial(self) -> list[Path]:
        kept = []
        for final, tmp in self.pairs:
            if tmp.exists():
                os.replace(tmp, staged_name(final, "partial"))
                kept.append(staged_name(final, "partial"))
        return kept


def _outputs(args, scenario: Scenario):
    """Every output checked (and the default folder made) before any work: (rrd, video, json, out_dir,
    the folders created)."""
    from ..observers.video import CAMERAS, VIDEO_SUFFIXES

    one_of(args.camera, CAMERAS, "--camera")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        raise ConfigError(f"--max-time must be a number of seconds > 0, got {args.max_time}")
    outputs_given = any((args.rrd, args.video, args.json, args.rerun_connect))
    out_dir = None
    created: list[Path] = []
    rrd, video_path, json_path = args.rrd, args.video, args.json
    if not outputs_given or args.out_dir:
        out_dir = Path(args.out_dir) if args.out_dir else DEFAULT_OUT / scenario.id
        created = _make_folder(out_dir)
        rrd = rrd or str(out_dir / "run.rrd")
        video_path = video_path or str(out_dir / "run.mp4")
        json_path = json_path or str(out_dir / "run.json")
    try:
        output_path(json_path, "--json", example="run.json", stdout_ok=True)
        output_path(rrd, "--rrd", suffixes=(".rrd",), example="run.rrd")
        output_path(video_path, "--video", suffixes=VIDEO_SUFFIXES, example="run.mp4")
    except BaseException:
        _remove_folders(created)
        raise
    return rrd, video_path, json_path, out_dir, created


def _video_settings(camera: str) -> dict:
    """The default job's video: 10 frames per second of simulated time, the chase view rendered at
    5 Hz (every 2nd frame; "both": each view 480 x 360, the chase view rendered at half that and
    scaled up), x264's ultrafast preset. The Burger moves at most 2.2 cm between frames at 0.22 m/s
    (a fifth of an overview pixel on the project's hospital map) and the chase view changes at 5 Hz
    either way, so 15 frames per second showed the reader nothing more for half again the cost.
    On the CPU renderer this keeps the job a small multiple of the same run without outputs
    (scripts/bench_default_job.py)."""
    common = {"fps": 10, "chase_every": 2, "preset": "ultrafast"}
    return {"width": 480, "height": 360, "chase_scale": 2, **common} if camera == "both" else common


def _rtf_text(v: float) -> str:
    """A real-time factor to two significant figures (0.71x, 0.049x, 1.9x), whole numbers from 10x."""
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.0f}x" if v >= 9.95 else f"{v:.2g}x"


def execute(args) -> int:
    scenario = _scenario(args)
    rrd, video_path, json_path, out_dir, created = _outputs(args, scenario)
    try:
        return _execute(args, scenario, rrd, video_path, json_path, out_dir)
    except BaseException:
        _remove_folders(created)   # only while empty: a refused run leaves no folder it made
        raise


def _execute(args, scenario: Scenario, rrd, video_path, json_path, out_dir) -> int:
    from ..episode import setup
    from ..observers.adapters import ProgressObserver, RerunObserver, VideoObserver
    from ..observers.progress import Progress

    to_stdout = json_path == "-"
    if args.planner:
        check_planner_name(args.planner)
    controller = check_controller_name(args.controller) if args.controller else None
    overrides = {**({"planner": args.planner} if args.planner else {}),
                 **({"controller": controller} if controller else {}),
                 **({"seed": args.seed} if args.seed is not None else {}),
                 **({"max_time": args.max_time} if args.max_time is not None else {}),
                 **({"localization": "odometry"} if args.odometry else {})}
    config = load_cli_config(args.params, defaults={"planner": scenario.planner, **scenario.params},
                             overrides=overrides)
    planner = config.planner.name
    progress = Progress(scenario.id, unit="m", quiet=to_stdout)
    if video_path:
        from ..observers.video import ensure_gl_backend

        ensure_gl_backend()  # MUJOCO_GL must be chosen before mujoco is first imported
    run_setup = setup(scenario, config, resolution=args.resolution, on_stage=progress.stage)
    world, goal = run_setup.world, run_setup.goal
    if goal != tuple(scenario.goal):
        say(f"{scenario.id}: goal ({scenario.goal[0]:g}, {scenario.goal[1]:g}) cannot be reached; driving to "
            f"({goal[0]:.3f}, {goal[1]:.3f}) within the planner's tolerance {config.planner.tolerance:g} m",
            json_to_stdout=True)

    logger = video = None
    staged = StagedOutputs((rrd, video_path, json_path))
    deferred: list[InputError] = []  # output problems met during the run: reported after it, other outputs kept
    try:
        if rrd or args.rerun_connect:
            from ..observers.rerun_log import RerunLogger

            logger = RerunLogger(rrd_path=staged.staged(rrd), connect=args.rerun_connect, recording_name=scenario.id)
        if video_path:
            from ..observers.video import VideoParams, VideoRecorder

            video = VideoRecorder(world.scene_model, staged.staged(video_path),
                                  params=VideoParams(camera=args.camera, overlay=True, **_video_settings(args.camera)))
            video.set_goal(goal, config.goal_checker.xy_goal_tolerance)
    except BaseException:
        if logger is not None:
            logger.close()
        staged.discard()
        raise

    progress.stage(f"planning with {planner} and driving")
    import time

    state = {"total": None, "t0": time.perf_counter()}

    def on_progress(t: float, remaining: float) -> None:
        if state["total"] is None:
            state["total"] = max(remaining, 1e-6)
            progress.set_total(state["total"])
        total = state["total"]
        done = max(0.0, total - remaining)

        def text() -> str:
            wall = time.perf_counter() - state["t0"]
            rtf = t / wall if wall > 0 else 0.0
            return (f"sim {t:6.1f} s, route {done:5.1f} / {total:.1f} m ({100 * done / total:3.0f} %), "
                    f"{rtf:4.1f}x real time")

        progress.update(done, text)

    finished = False
    try:
        try:
            observers = ([RerunObserver(logger)] if logger is not None else []) + \
                        ([VideoObserver(video)] if video is not None else []) + \
                        ([] if progress.quiet else [ProgressObserver(on_progress)])
            result = run_setup.episode(observers=observers).run(scenario.start, goal)
            deferred.extend(result.output_errors)
            finished = True
        finally:
            progress.close()
            if video is not None:
                try:
                    video.close()
                except InputError as exc:
                    deferred.append(exc)
            if logger is not None:
                logger.close()
    finally:
        if not finished:
            kept = staged.keep_partial()
            if kept:
                print(f"{scenario.id}: run cut short; partial outputs kept as {', '.join(map(str, kept))}",
                      file=sys.stderr)

    doc = {"scenario_id": scenario.id, "map": scenario.map, "planner": planner,
           "start": list(scenario.start), "goal": list(scenario.goal), "planned_goal": list(goal),
           **result.to_json(), "world": world.cells, "config": dict(config.config),
           "parameter_warnings": list(config.parameter_warnings)}
    if scenario.metric is not None:
        doc["metric"] = scenario.metric.of_run(result, scenario.start, scenario.goal)
    text = json.dumps(doc, indent=2)
    if json_path == "-":
        print(text)
    elif json_path:
        Path(staged.staged(json_path)).write_text(text + "\n")
    staged.commit()     # the run's files replace the previous run's together
    if not to_stdout:       # with --json - stdout is the document and stderr stays for problems
        clearance = "n/a (no wall within reach)" if not math.isfinite(result.min_clearance_m) \
            else f"{result.min_clearance_m * 100:.1f} cm"
        print(f"{scenario.id}: {result.status} in {result.sim_time_s:.1f} s simulated "
              f"({_rtf_text(result.real_time_factor)} real time), plan {result.path_length_m:.2f} m, "
              f"final error {result.final_position_error_m * 100:.1f} cm, body clearance {clearance}")
        if "metric" in doc:
            m = doc["metric"]
            print(f"BARN metric: {m['status']}, time {m['time_s'] if m['time_s'] is None else round(m['time_s'], 1)} s, "
                  f"optimal {m['optimal_time_s']:.1f} s, score {m['score']:.4f}")
        if out_dir is not None:
            print(f"outputs in {out_dir}/" + (f" (watch the run: rerun {rrd})" if rrd else ""))
    if deferred:
        raise deferred[0]
    if not result.ok:
        from ..errors import JobFailedError

        raise JobFailedError(f"{scenario.id}: {result.status}" + (f": {result.message}" if result.message else ""))
    return 0
