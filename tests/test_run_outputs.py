"""Issue 25, part 5: ``gpp-sim run``'s output files and folder, its summary line and help, batch warnings."""

from __future__ import annotations

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported (the video renders)

from pathlib import Path

import numpy as np
import pytest

from gpp_sim.cli import build_parser, main
from gpp_sim.map.maps import OccupancyMap


@pytest.fixture()
def room(tmp_path):
    """3 x 3 m at 0.05 m: border walls, a wall block (x 1.0-1.25, y 1.0-2.0), unknown cells at x, y 2.25-2.75."""
    d = np.zeros((60, 60), np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    d[20:40, 20:25] = 100
    d[45:55, 45:55] = -1
    return str(OccupancyMap.from_array(d, resolution=0.05).save(tmp_path / "room.yaml"))


@pytest.mark.parametrize("pose_args", [
    ["--start", "1.1", "1.5", "0", "--goal", "2.5", "0.5", "0"],                       # start in the wall block
    ["--start", "0.5", "0.5", "0", "--goal", "2.5", "2.5", "0"],                       # goal in unknown space
    ["--start", "0.5", "0.5", "0", "--goal", "2.5", "0.5", "0", "--planner", "nope"],  # unknown planner
])
def test_a_run_refused_before_driving_leaves_no_folder(room, tmp_path, pose_args, capsys):
    out = tmp_path / "new" / "deeper"
    assert main(["run", "--map", room, *pose_args, "--out-dir", str(out)]) == 2
    assert not (tmp_path / "new").exists()
    assert len(capsys.readouterr().err.strip().splitlines()[-1:]) == 1


def test_a_refused_run_keeps_a_folder_that_was_there(room, tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    assert main(["run", "--map", room, "--start", "1.1", "1.5", "0", "--goal", "2.5", "0.5", "0",
                 "--out-dir", str(out)]) == 2
    assert out.is_dir()


def test_video_under_a_file_says_it_is_a_file(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["run", "--video", str(afile / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert f"{afile} is a file, not a folder" in err and "does not exist" not in err


def test_interrupted_run_keeps_the_previous_run_and_names_its_partial_files(room, tmp_path, monkeypatch, capsys):
    """Ctrl-C: the new video and recording are kept as run.partial.*, never beside the old run.json."""
    from gpp_sim.episode import Episode

    out = tmp_path / "out"
    out.mkdir()
    (out / "run.json").write_text('{"previous": true}\n')
    real = Episode.step

    def interrupted(self, *a, **kw):       # Ctrl-C half a simulated second in
        if self.data.time > 0.5:
            raise KeyboardInterrupt
        return real(self, *a, **kw)

    monkeypatch.setattr(Episode, "step", interrupted)
    args = ["run", "--map", room, "--start", "0.5", "0.5", "0", "--goal", "2.5", "0.5", "0", "--out-dir", str(out)]
    assert main(args) == 130
    names = sorted(p.name for p in out.iterdir())
    assert names == ["run.json", "run.partial.mp4", "run.partial.rrd"], names
    assert json.loads((out / "run.json").read_text()) == {"previous": True}
    assert "run.partial.mp4" in capsys.readouterr().err
    import imageio.v3 as iio

    assert 5 <= sum(1 for _ in iio.imiter(out / "run.partial.mp4")) <= 12    # 0.5-0.6 s at 10 fps: finished, readable



def test_staged_outputs_move_into_place_together(tmp_path):
    """A finished run's files replace the previous run's, all of them (one its writer failed to make
    included); a cut-short run's become .partial; a run that never drove leaves none."""
    from gpp_sim.cli.run import StagedOutputs

    finals = [tmp_path / "run.json", tmp_path / "run.mp4", tmp_path / "run.rrd"]
    for f in finals:
        f.write_text("old")
    staged = StagedOutputs([str(f) for f in finals] + ["-", None])
    assert [Path(staged.staged(str(f))).name for f in finals] == \
        ["run.in-progress.json", "run.in-progress.mp4", "run.in-progress.rrd"]
    assert staged.staged("-") == "-"
    Path(staged.staged(str(finals[0]))).write_text("new json")
    Path(staged.staged(str(finals[2]))).write_text("new rrd")
    staged.commit()                                   # the video writer failed: no new video
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.rrd"]
    assert finals[0].read_text() == "new json" and finals[2].read_text() == "new rrd"

    again = StagedOutputs([str(f) for f in finals])
    Path(again.staged(str(finals[1]))).write_text("cut")
    assert again.keep_partial() == [tmp_path / "run.partial.mp4"]
    assert (tmp_path / "run.partial.mp4").read_text() == "cut" and finals[0].read_text() == "new json"
    never = StagedOutputs([str(f) for f in finals])
    Path(never.staged(str(finals[2]))).write_text("x")
    never.discard()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.partial.mp4", "run.rrd"]


def test_real_time_factor_printed_with_sensible_precision():
    from gpp_sim.cli.run import _rtf_text

    assert [_rtf_text(v) for v in (0.71, 0.049, 1.94, 9.96, 14.2, 153.4)] == \
        ["0.71x", "0.049x", "1.9x", "10x", "14x", "153x"]


def test_run_help_lists_every_registered_planner():
    from gpp_sim.planner import PLANNERS

    parser = build_parser("run")
    sub = next(a for a in parser._actions if a.dest == "command").choices["run"]
    text = " ".join(sub.format_help().split())
    assert "global-planner" in PLANNERS
    for name in PLANNERS:
        assert name in text, name


def test_batch_worker_prints_each_parameter_warning_as_one_line(capsys):
    from gpp_sim.experiments.batch import run_scenario
    from gpp_sim.resources import maps_dir
    from gpp_sim.experiments.scenarios import Scenario

    s = Scenario("w1", str(maps_dir() / "small.yaml"), (1.0, 1.0, 0.0), (1.6, 1.0, 0.0),
                 params={"bogus_key": 1, "max_time": 0.2})
    row = run_scenario(s)
    assert row["error"] is None
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err == ["gpp-sim batch: scenario w1: warning: scenario w1 params: bogus_key: unknown parameter, ignored"]
