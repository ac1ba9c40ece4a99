"""Where mj_step's time goes as walls are added: MuJoCo's own stage timers, per step, for model variants.

    .venv/bin/python scripts/profile_step.py [--map ../shared/extmaps/ros/aws_hospital/hospital.yaml]
                                             [--steps 4000] [--repeat 5]

Variants (same robot, same arc from the map's home pose, best of ``--repeat``):
plane (robot alone), full (every wall box a collidable geom in the world body),
walls contype=0 (walls kept as non-colliding geoms), + mjENBL_SLEEP (static geoms'
kinematics skipped), mid phase disabled, walls in one static child body, a pool of
16 mocap bodies, and the collision pool (robot + floor + refitted wall slots,
gpp_sim/world/physics_pool.py). Prints microseconds per step by stage (mjTIMER_*) and
the rate relative to the plane. docs/physics.md records a run.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mujoco  # noqa: E402

from gpp_sim.map.maps import OccupancyMap  # noqa: E402
from gpp_sim.resources import aws_hospital_map  # noqa: E402
from gpp_sim.world.robot import BURGER, MODEL_FILENAME, RobotHandles  # noqa: E402
from gpp_sim.sim import SimWorld  # noqa: E402
from gpp_sim.world.scene import WorldParams, home_pose, models_dir, plane_world_xml, world_xml  # noqa: E402

STAGES = ("STEP", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD", "COL_NARROW", "POS_MAKE",
          "VELOCITY", "ACTUATION", "CONSTRAINT", "ADVANCE")


def profile(model, pose, steps: int, repeat: int, world=None) -> tuple[float, dict]:
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_pose(model, data, *pose)
    h.set_wheel_speeds(data, *BURGER.wheel_speeds(0.2, 0.3))
    if world is not None:
        world.prepare_pool(0.05)
        world.pool.update(data)
    mujoco.mj_step(model, data, 100)
    best, stages = 0.0, {}
    for _ in range(repeat):
        for t in data.timer:
            t.duration = 0.0
            t.number = 0
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, steps)
        rate = steps / (time.perf_counter() - t0)
        if rate > best:
            best = rate
            stages = {s: 1e6 * data.timer[int(getattr(mujoco.mjtTimer, f"mjTIMER_{s}"))].duration / steps
                      for s in STAGES}
    return best, stages


def compile_xml(xml: str, *, enable: int = 0, disable: int = 0):
    spec = mujoco.MjSpec.from_string(xml)
    spec.option.enableflags |= enable
    spec.option.disableflags |= disable
    return spec.compile()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", type=Path, default=aws_hospital_map())
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    occ = OccupancyMap.load(args.map)
    pose = home_pose(occ)
    xml = world_xml(occ, WorldParams(), robot_include=(models_dir() / MODEL_FILENAME).as_posix())
    nowall = 'group="1" contype="0" conaffinity="0" material="wall"'
    vis = xml.replace('group="1" material="wall"', nowall)
    static_body = (xml.replace('<geom name="wall_0"', '<body name="walls"><geom name="wall_0"')
                   .replace("  </worldbody>", "</body>\n  </worldbody>"))
    mocap = "".join(f'<body name="m{k}" mocap="true" pos="{1000 + k} 1000 -10"><geom type="box" size="0.1 0.1 0.25"/>'
                    "</body>" for k in range(16))
    sleep = int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    pooled = SimWorld(occ)
    variants = [
        ("plane (robot alone)", compile_xml(plane_world_xml()), None),
        ("full: wall boxes in the world body", compile_xml(xml), None),
        ("walls contype=0", compile_xml(vis), None),
        ("walls contype=0 + mjENBL_SLEEP", compile_xml(vis, enable=sleep), None),
        ("full + mid phase disabled", compile_xml(xml, disable=int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)), None),
        ("walls in one static child body", compile_xml(static_body), None),
        ("contype=0 + sleep + 16 mocap boxes", compile_xml(re.sub("  </worldbody>", mocap + "</worldbody>", vis),
                                                          enable=sleep), None),
        (f"collision pool ({pooled.pool.contact.size} slots)", pooled.model, pooled),
    ]
    walls = len(pooled.pool.walls)
    print(f"map {args.map.name}: {walls} wall boxes; us per step by stage (MuJoCo timers), best of {args.repeat}")
    print(f"{'variant':38s} {'ngeom':>5s} {'steps/s':>8s} {'ratio':>6s} " + " ".join(f"{s[:10]:>10s}" for s in STAGES))
    base = None
    for label, model, pool in variants:
        rate, st = profile(model, pose, args.steps, args.repeat, pool)
        base = base or rate
        print(f"{label:38s} {model.ngeom:5d} {rate:8.0f} {rate / base:6.3f} "
              + " ".join(f"{st[s]:10.2f}" for s in STAGES))
    return 0


if __name__ == "__main__":
    sys.exit(main())
