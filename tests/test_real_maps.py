"""The real-map closed-loop suite, CI-sized: a few pairs on every shared ROS map (willow_2010
and the Nav2 warehouse with their unknown cells among them), gpp and navfn, collision-free."""

from __future__ import annotations

import json

from gpp_sim.experiments.real_maps import Job, jobs_for, run_suite, suite_maps, summarise
from gpp_sim.resources import maps_dir


def test_every_shared_ros_map_arrives_without_contact(extmaps):
    """Nav2's defaults (allow_unknown: true: the planner crosses unknown space and the lidar finds
    its walls) on every map but willow_2010, whose walls are antialiased grey pixels that
    map_server reads as unknown (shared/extmaps/SOURCES.md): there a planner allowed into unknown
    space plans through the walls, and navfn's robot on pair 1 of this set ends stuck 5 m from
    the goal after 58 m of searching, so that map runs with allow_unknown: false, as its users set
    (``map_settings``, which eval_real_maps.py applies too)."""
    maps = [m for m in suite_maps(extmaps) if "extmaps" in str(m)]
    assert {m.parent.name for m in maps} >= {"willow_2010", "nav2_warehouse", "aws_hospital", "aws_small_house"}
    jobs = jobs_for(maps, ["gpp", "navfn"], 2, seed=7, max_distance=10.0)
    assert {dict(j.params).get("allow_unknown") for j in jobs if "willow_2010" in j.map} == {False}
    assert all("allow_unknown" not in dict(j.params) for j in jobs if "willow_2010" not in j.map)
    rows = list(run_suite(jobs, workers=1))
    assert len(rows) == len(jobs) == 2 * 2 * len(maps)
    bad = [(r["map"], r["planner"], r["status"], r["message"]) for r in rows if r["status"] != "arrived"]
    assert not bad
    for s in summarise(rows):
        assert s["arrived"] == s["runs"] and s["collision"] == 0
        assert s["min_clearance_m"] is None or s["min_clearance_m"] > 0


def test_the_suite_writes_as_it_goes_and_resumes(tmp_path):
    small = maps_dir() / "small.yaml"
    jobs = jobs_for([small], ["gpp"], 2, seed=1)
    out = tmp_path / "r.jsonl"
    first = list(run_suite(jobs[:1], workers=1, out=out))
    assert [json.loads(x)["key"] for x in out.read_text().splitlines()] == [jobs[0].key]
    rows = list(run_suite(jobs, workers=1, out=out, resume=True))
    assert rows[0] == first[0]  # read back, not run again
    assert [json.loads(x)["key"] for x in out.read_text().splitlines()] == [j.key for j in jobs]
    assert all(isinstance(j, Job) for j in jobs)


def test_a_job_with_a_parameter_file_reads_it_and_keeps_its_own_key_and_chunk(extmaps):
    import warnings

    from gpp_sim.experiments.real_maps import chunks

    humble = str(extmaps / "nav2_params" / "nav2_params_humble.yaml")
    m = str(maps_dir() / "small.yaml")
    plain = Job(m, "gpp", 0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    filed = Job(m, "gpp", 0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), params=(("controller", "regulated_pure_pursuit"),),
                params_file=humble)
    assert plain.key != filed.key and filed.key.endswith(humble)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert plain.config().sim.controller == "regulated_pure_pursuit"
        assert Job(m, "gpp", 0, (0, 0, 0), (1, 0, 0), params_file=humble).config().sim.controller == "dwb"
        c = filed.config()                  # the file, then the job's own params on top
    assert c.sim.controller == "regulated_pure_pursuit" and c.sim.planner == "gpp"
    assert c.sim.xy_goal_tolerance == 0.25 and c.progress_checker.movement_time_allowance == 10.0
    assert [len(c) for c in chunks([plain, filed, filed, plain], 6)] == [1, 2, 1]
