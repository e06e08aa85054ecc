"""Looking at a run: top view, video and camera frame dumps."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sim_bridge.topview import RunRecorder, TopView, depth_colour, save_camera_frame, save_png
from sim_bridge.world import World

SC = {"robots": [{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]},
                 {"name": "messenger", "kind": "messenger", "pose": [5.5, 3.0, 180],
                  "camera": {"width": 160, "height": 120}}],
      "humans": [{"name": "h", "pose": [8.0, 2.0, 90]}]}


def test_top_view_draws_robots_trails_and_goals(tmp_path):
    world = World.from_scenario(SC)
    view = TopView(world.static)
    empty = view.draw(world, trails=False, title="")
    for _ in range(30):
        world.set_cmd_vel("package", 0.5, 0.4)
        world.step(0.1)
    odo = world.odometry("package")
    img = view.draw(world, goals=[(10.0, 4.0)],
                    odom_trails={"package": [world.odom_to_map("package", 0, 0, 0)[:2],
                                             world.odom_to_map("package", odo.x, odo.y, odo.yaw)[:2]]})
    assert img.shape == empty.shape and img.dtype == np.uint8
    # the package robot is drawn blue where it is now (behind its heading tick); the goal is a red cross
    x, y, yaw = world.true_pose("package")
    col, row = np.round(view.px(x - 0.1 * np.cos(yaw), y - 0.1 * np.sin(yaw))).astype(int)
    assert tuple(img[row, col]) == (40, 90, 220)
    gc, gr = np.round(view.px(10.0, 4.0)).astype(int)
    assert img[gr, gc, 0] > 200 and img[gr, gc, 1] < 80
    assert (img != empty).any(axis=2).sum() > 500
    path = save_png(tmp_path / "top.png", img)
    assert cv2.imread(str(path)).shape == img.shape


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_run_recorder_writes_a_video(tmp_path, suffix):
    if suffix == ".gif":
        pytest.importorskip("PIL")
    world = World.from_scenario(SC)
    rec = RunRecorder(TopView(world.static, px_per_m=20), every_s=0.5)
    for _ in range(20):
        world.set_cmd_vel("package", 0.5, 0.0)
        world.step(0.1)
        rec.maybe_add(world)
    assert len(rec.frames) == 4
    out = rec.write(tmp_path / f"run{suffix}")
    assert out.stat().st_size > 1000
    with pytest.raises(ValueError):
        rec.write(tmp_path / "run.avi")


def test_camera_frames_dump_as_png(tmp_path):
    world = World.from_scenario(SC)
    files = save_camera_frame(tmp_path, "package", 1, world.render_camera("package"))
    assert [f.name for f in files] == ["package_000001_rgb.png", "package_000001_depth.png"]
    files = save_camera_frame(tmp_path, "messenger", 1, world.render_camera("messenger"))
    assert [f.name for f in files] == ["messenger_000001_rgb.png"]  # RGB-only camera
    d = depth_colour(np.array([[0, 1000], [4000, 9000]], np.uint16))
    assert tuple(d[0, 0]) == (0, 0, 0) and d[0, 1].any()


def test_the_render_benchmark_runs_and_prints_its_figures(capsys):
    from sim_bridge.bench import main

    assert main(["--frames", "3", "--no-depot"]) == 0
    out = capsys.readouterr().out
    assert "render testbed 640x480 RGB-D: median" in out and "physics step" in out
    assert main(["--frames", "0"]) == 2
