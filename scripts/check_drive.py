"""Drive checks of the MuJoCo TurtleBot3 Burger on a flat floor (issue 5 targets).

    .venv/bin/python scripts/check_drive.py [--timestep 0.005] [--json OUT]

Prints, for each manoeuvre, the measured figure, the target and PASS/FAIL:
straight 0.22 m/s (speed within 3 % from 1 s on), spin 2.84 rad/s (yaw rate
within 5 %), arcs (curvature within 5 % of w / v), full-speed reversal (no
tipping: tilt under 10 deg, no chassis contact), lateral slip on a 5 m line
(under 1 mm per metre). Commands go through DiffDriveSpec.wheel_speeds, i.e.
the same limits the closed loop uses. Exit status 0 when all pass.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gpp_sim.world.robot import BURGER, DiffDriveSpec, RobotHandles  # noqa: E402
from gpp_sim.world.scene import FLOOR_GEOM, build_plane_model  # noqa: E402


class Rig:
    def __init__(self, timestep: float, yaw0: float = 0.0):
        self.model = build_plane_model(start=(0.0, 0.0, yaw0))
        self.model.opt.timestep = timestep
        self.data = mujoco.MjData(self.model)
        self.h = RobotHandles.from_model(self.model)
        self.spec = DiffDriveSpec.from_model(self.model)
        self.floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        mujoco.mj_forward(self.model, self.data)

    def drive(self, v: float, w: float, seconds: float, every=None):
        left, right = self.spec.wheel_speeds(v, w)
        self.h.set_wheel_speeds(self.data, left, right)
        n = int(round(seconds / self.model.opt.timestep))
        rows = []
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            rows.append(self.sample())
            if every is not None:
                every(self)
        return np.array(rows)

    def sample(self):
        x, y, yaw = self.h.pose(self.data)
        v, vl, wz = self.h.body_twist(self.data)
        return [self.data.time, x, y, yaw, v, vl, wz, self.h.tilt(self.data)]

    def chassis_contacts(self) -> int:
        d = self.data
        n = 0
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if g1 in self.h.chassis_geoms or g2 in self.h.chassis_geoms:
                n += 1
        return n

    def warnings(self) -> int:
        return int(sum(w.number for w in self.data.warning))


def window(rows, t0, t1):
    t = rows[:, 0] - rows[0, 0] + rows[1, 0] - rows[0, 0]
    return rows[(t >= t0 - 1e-9) & (t <= t1 + 1e-9)]


def check_straight(ts):
    rig = Rig(ts)
    rows = window(rig.drive(0.22, 0.0, 3.0), 1.0, 3.0)
    err = np.abs(rows[:, 4] - 0.22) / 0.22
    return {"name": "straight 0.22 m/s", "measured": float(rows[:, 4].mean()),
            "worst_rel_error": float(err.max()), "target": 0.03, "pass": bool(err.max() <= 0.03),
            "warnings": rig.warnings()}


def check_spin(ts):
    rig = Rig(ts)
    rows = window(rig.drive(0.0, BURGER.max_angular_speed, 3.0), 1.0, 3.0)
    mean = float(np.unwrap(rows[:, 3])[-1] - np.unwrap(rows[:, 3])[0]) / float(rows[-1, 0] - rows[0, 0])
    err = abs(mean - 2.84) / 2.84
    worst = float(np.abs(rows[:, 6] - 2.84).max() / 2.84)
    drift = float(np.hypot(rows[-1, 1], rows[-1, 2]))
    return {"name": "spin 2.84 rad/s (mean yaw rate 1-3 s)", "measured": mean, "rel_error": err,
            "worst_instant_rel_error": worst, "target": 0.05, "pass": bool(err <= 0.05),
            "centre_drift_m": drift, "warnings": rig.warnings(),
            "note": f"wheel limit {BURGER.max_wheel_speed} rad/s allows "
                    f"{BURGER.max_wheel_speed * BURGER.wheel_radius / (BURGER.wheel_separation / 2):.3f} rad/s"}


def check_arcs(ts):
    out = []
    for v, w in ((0.20, 0.5), (0.15, 1.2), (0.10, -2.0), (0.22, 2.0), (-0.15, 0.8)):
        rig = Rig(ts)
        rows = window(rig.drive(v, w, 4.0), 1.0, 4.0)
        kappa_cmd = w / v
        kappa = rows[:, 6].mean() / rows[:, 4].mean()
        err = abs(kappa - kappa_cmd) / abs(kappa_cmd)
        out.append({"name": f"arc v={v} w={w}", "measured": float(kappa), "commanded": kappa_cmd,
                    "worst_rel_error": float(err), "target": 0.05, "pass": bool(err <= 0.05),
                    "warnings": rig.warnings()})
    return out


def check_reversal(ts):
    rig = Rig(ts)
    rig.drive(0.22, 0.0, 2.0)
    hits = []
    rows = rig.drive(-0.22, 0.0, 2.0, every=lambda r: hits.append(r.chassis_contacts()))
    rows2 = rig.drive(0.22, 0.0, 2.0, every=lambda r: hits.append(r.chassis_contacts()))
    tilt = float(max(rows[:, 7].max(), rows2[:, 7].max()))
    k = max(1, int(round(0.02 / ts)))  # speed change over 20 ms, smooths contact jitter
    acc = float(np.abs((rows[k:, 4] - rows[:-k, 4]) / (rows[k:, 0] - rows[:-k, 0])).max())
    ok = tilt < math.radians(10.0) and max(hits) == 0 and rows[-1, 4] < -0.2
    return {"name": "full-speed reversal", "max_tilt_deg": math.degrees(tilt), "peak_decel_mps2": acc,
            "chassis_contacts": int(max(hits)), "final_speed": float(rows[-1, 4]), "pass": bool(ok),
            "warnings": rig.warnings()}


def check_slip(ts):
    out = []
    for yaw0 in (0.0, 0.7):
        rig = Rig(ts, yaw0)
        rows = rig.drive(0.22, 0.0, 5.0 / 0.22 + 1.0)
        dist = float(np.trapezoid(np.abs(rows[:, 4]), rows[:, 0]))
        lat = float(np.trapezoid(rows[:, 5], rows[:, 0]))
        # cross-track error of the end point from the start line
        c, s = math.cos(yaw0), math.sin(yaw0)
        cross = float(-s * rows[-1, 1] + c * rows[-1, 2])
        per_m = abs(lat) / dist * 1000.0
        out.append({"name": f"lateral slip, heading {yaw0} rad", "distance_m": dist,
                    "lateral_slip_mm_per_m": per_m, "cross_track_mm": cross * 1000.0,
                    "heading_change_rad": float(rows[-1, 3] - yaw0), "target": 1.0,
                    "pass": bool(per_m < 1.0), "warnings": rig.warnings()})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timestep", type=float, default=0.005)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    results = [check_straight(args.timestep), check_spin(args.timestep), *check_arcs(args.timestep),
               check_reversal(args.timestep), *check_slip(args.timestep)]
    for r in results:
        extras = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                           for k, v in r.items() if k not in ("name", "pass"))
        print(f"{'PASS' if r['pass'] else 'FAIL'}  {r['name']}: {extras}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0 if all(r["pass"] and r["warnings"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
