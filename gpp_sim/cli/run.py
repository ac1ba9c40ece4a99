"""``gpp-sim run``: one closed-loop navigation run in MuJoCo.

With no arguments it runs the project's default scenario (the first entry of
``maps/scenarios.yaml``, on the hospital-like map) and writes ``run.json``,
``run.rrd`` and ``run.mp4`` to ``gpp_sim_runs/<scenario id>/``, which it prints.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..config import check_output_file, load_params
from ..errors import ConfigError, InputError
from ..resources import maps_dir, resolve_map
from ..scenarios import Scenario, load_scenarios
from ..sim import SimParams, SimWorld, check_pose_on_map, run  # imports mujoco lazily, after MUJOCO_GL is chosen

DEFAULT_OUT = Path("gpp_sim_runs")


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="closed-loop run: plan, follow with pure pursuit, check arrival")
    p.add_argument("--map", help="ROS map YAML, MovingAI .map, or a project map name")
    p.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "YAW"))
    p.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "YAW"))
    p.add_argument("--scenario", help="scenario YAML (runs the entry chosen by --id, else the first)")
    p.add_argument("--id", help="scenario id within --scenario")
    p.add_argument("--planner", help="planner name (gpp, astar-pf, relaxed-astar, navfn, wavefront)")
    p.add_argument("--params", help="parameter YAML with Nav2 names (cost map, planner, controller, sim)")
    p.add_argument("--rrd", help="write a rerun recording here")
    p.add_argument("--rerun-connect", metavar="ADDRESS", help="stream to a running rerun viewer (gRPC URL)")
    p.add_argument("--video", help="write an MP4 here")
    p.add_argument("--camera", default="tracking", help="video camera: tracking, overview or both")
    p.add_argument("--json", help="write the run result as JSON here ('-' for stdout)")
    p.add_argument("--out-dir", help="folder for the default outputs when no output option is given")
    p.add_argument("--max-time", type=float, help="simulated-time limit in seconds")
    p.add_argument("--resolution", type=float, help="cell size of a MovingAI .map in metres (default 1)")
    p.add_argument("--seed", type=int, help="seed of the sensor noise (default 0)")
    p.add_argument("--odometry", action="store_true", help="localise by wheel odometry instead of ground truth")
    p.set_defaults(execute=execute)


def _scenario(args) -> Scenario:
    explicit = args.map or args.start or args.goal
    if args.scenario and explicit:
        raise ConfigError("give either --scenario FILE or --map/--start/--goal, not both")
    if explicit:
        if not (args.map and args.start and args.goal):
            raise ConfigError("--map, --start X Y YAW and --goal X Y YAW go together")
        for name, pose in (("start", args.start), ("goal", args.goal)):
            if not all(math.isfinite(v) for v in pose):
                raise ConfigError(f"--{name} {pose} must be finite numbers")
        path = resolve_map(args.map)
        return Scenario(f"{Path(path).stem}-run", str(path), tuple(args.start), tuple(args.goal))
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


def execute(args) -> int:
    scenario = _scenario(args)
    params = dict(scenario.params)
    params.update(load_params(args.params))
    planner = args.planner or params.pop("planner", None) or scenario.planner
    if not isinstance(planner, str):
        raise ConfigError(f"planner must be a planner name, got {planner!r}")
    sim_params = SimParams.from_mapping({**params, "planner": planner,
                                         **({"seed": args.seed} if args.seed is not None else {}),
                                         **({"max_time": args.max_time} if args.max_time is not None else {}),
                                         **({"localization": "odometry"} if args.odometry else {})},
                                        source=args.params or "scenario")

    from ..planner import PLANNERS

    outputs_given = any((args.rrd, args.video, args.json, args.rerun_connect))
    if args.video or not outputs_given or args.out_dir:
        from ..video import ensure_gl_backend

        ensure_gl_backend()  # MUJOCO_GL must be chosen before mujoco is first imported
    if planner not in PLANNERS:
        raise ConfigError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    world = SimWorld.from_map(scenario.map, params, physics_timestep=sim_params.physics_timestep,
                              resolution=args.resolution)
    check_pose_on_map(world, scenario.start, "start")
    check_pose_on_map(world, scenario.goal, "goal")

    out_dir = None
    rrd, video_path, json_path = args.rrd, args.video, args.json
    if not outputs_given or args.out_dir:
        out_dir = Path(args.out_dir) if args.out_dir else DEFAULT_OUT / scenario.id
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create output folder {out_dir} ({exc.strerror or exc})") from None
        rrd = rrd or str(out_dir / "run.rrd")
        video_path = video_path or str(out_dir / "run.mp4")
        json_path = json_path or str(out_dir / "run.json")
    if json_path and json_path != "-":
        check_output_file(json_path, what="--json result file", example="run.json")
    deferred: list[InputError] = []  # output problems: reported after the run, other outputs kept
    logger = video = None
    if rrd or args.rerun_connect:
        from ..rerun_log import RerunLogger

        try:
            logger = RerunLogger(rrd_path=rrd, connect=args.rerun_connect, recording_name=scenario.id)
        except InputError as exc:
            deferred.append(exc)
    if video_path:
        from ..video import VideoParams, VideoRecorder

        try:
            video = VideoRecorder(world.model, video_path, params=VideoParams(camera=args.camera))
        except InputError as exc:
            deferred.append(exc)

    quiet = json_path == "-" or not sys.stderr.isatty()
    bar = None
    if not quiet:
        from tqdm import tqdm

        bar = tqdm(total=100, desc=scenario.id, unit="%", leave=False, file=sys.stderr,
                   bar_format="{desc}: {percentage:3.0f}% |{bar}| sim {postfix}")

    def progress(t: float, remaining: float, _state={"total": None}) -> None:
        if _state["total"] is None:
            _state["total"] = max(remaining, 1e-6)
        done = 100.0 * (1.0 - remaining / _state["total"])
        bar.n = max(0.0, min(100.0, done))
        bar.set_postfix_str(f"{t:.1f} s", refresh=False)
        bar.refresh()

    try:
        result = run(world, scenario.start, scenario.goal, params=sim_params, planner_params=params,
                     controller_params=params, logger=logger, video=video,
                     on_progress=progress if bar is not None else None)
        deferred.extend(result.output_errors)
    finally:
        if bar is not None:
            bar.close()
        if video is not None:
            try:
                video.close()
            except InputError as exc:
                deferred.append(exc)
        if logger is not None:
            logger.close()

    doc = {"scenario_id": scenario.id, "map": scenario.map, "planner": planner,
           "start": list(scenario.start), "goal": list(scenario.goal), **result.to_json()}
    text = json.dumps(doc, indent=2)
    if json_path == "-":
        print(text)
    elif json_path:
        Path(json_path).write_text(text + "\n")
    if json_path != "-":
        print(f"{scenario.id}: {result.status} in {result.sim_time_s:.1f} s simulated "
              f"({result.real_time_factor:.0f}x real time), plan {result.path_length_m:.2f} m, "
              f"final error {result.final_position_error_m * 100:.1f} cm, "
              f"min clearance {result.min_clearance_m * 100:.1f} cm")
        if out_dir is not None:
            print(f"outputs in {out_dir}/")
    if deferred:
        raise deferred[0]
    if not result.ok:
        from ..errors import JobFailedError

        raise JobFailedError(f"{scenario.id}: {result.status}" + (f": {result.message}" if result.message else ""))
    return 0
