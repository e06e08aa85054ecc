"""The pose reader's go_to: frames' rays combined, an unclear target waited for, a flickering label survived."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.pose.reader import CommandReader, FrameGeometry, ReaderParams, held_ray, target_is_clear
from services.pose.skeleton import POSES, BodyShape, place_in_map, skeleton_3d
from services.pose.vocabulary import Station
from shared.messages import PoseLandmarks
from sim_bridge.mission.walks import arm_offset_rad
from sim_bridge.render import LandmarkNoise, project_landmarks
from sim_bridge.robot_specs import ROBOT_KINDS

INFO = ROBOT_KINDS["messenger"].camera.info()


def _ray(heading_deg: float) -> FrameGeometry:
    a = math.radians(heading_deg)
    return FrameGeometry(ray_origin=np.array([0.0, 0.0, 1.4]), ray_direction=np.array([math.cos(a), math.sin(a), -0.4]))


def test_held_ray_averages_headings_across_the_wrap():
    origin, direction, se = held_ray([_ray(179.0), _ray(-179.0), _ray(180.0)])
    assert abs(math.degrees(math.atan2(direction[1], direction[0]))) == pytest.approx(180.0, abs=1e-6)
    assert math.degrees(se) == pytest.approx(0.47, abs=0.02)  # 0.82 deg spread over root 3
    assert held_ray([FrameGeometry()]) is None


def test_two_stations_close_in_angle_are_unclear_until_the_error_is_small():
    stations = [Station("near", 4.0, 0.0), Station("side", 4.0, 0.7)]  # 0 and 9.9 deg from the origin
    params = ReaderParams()
    assert target_is_clear((0.0, 0.0), (1.0, 0.0), math.radians(0.5), stations, params)
    assert not target_is_clear((0.0, 0.0), (1.0, 0.0), math.radians(3.5), stations, params)  # 9.9 < 3 + 2 x 3.5
    # half-way between the two: 5 deg from each
    assert not target_is_clear((0.0, 0.0), (math.cos(0.086), math.sin(0.086)), math.radians(0.5), stations, params)


def _pointing_frames(body: str, human_xy, aim_rad: float, seconds: float, rng, labels=None):
    """Noisy landmark sets (10 Hz, the messenger's camera at the origin facing +x) of a person pointing at aim."""
    pts_body = skeleton_3d(POSES[body], BodyShape())
    sh, wr = (11, 15) if "left" in body else (12, 16)
    origin = place_in_map(pts_body, 0.0, 0.0, 0.0)
    heading = aim_rad - arm_offset_rad(origin[sh], origin[wr], 0.0)
    pts_map = place_in_map(pts_body, human_xy[0], human_xy[1], heading)
    for k in range(int(seconds * 10)):
        # she points every way, her back to the camera too: the reader's rays are under test here, not whether
        # MediaPipe would find her (tests/test_landmark_envelope.py), so the envelope is off
        pts = project_landmarks(pts_map, (0.0, 0.0, 0.0), INFO, None, LandmarkNoise(), rng, envelope=False)
        yield PoseLandmarks(human="h", points=pts.tolist(), width=INFO.width, height=INFO.height, source="sim",
                            stamp=0.1 * k)


def _read(reader: CommandReader, frames):
    for lm in frames:
        _, cmd = reader.update(lm, INFO, (0.0, 0.0, 0.0))
        if cmd is not None and cmd.command == "go_to":
            return cmd, lm.stamp
    return None, None


def test_pointing_reads_the_right_station_more_often_than_single_frames_do():
    """Stations 8 deg apart as she sees them: one frame's ray is several degrees off, the combined ray is not."""
    rng = np.random.default_rng(5)
    human = (3.0, 0.0)
    right = wrong = 0
    for trial in range(40):
        aim = rng.uniform(-math.pi, math.pi)
        target = (human[0] + 4.0 * math.cos(aim), human[1] + 4.0 * math.sin(aim))
        other = (human[0] + 4.0 * math.cos(aim + math.radians(8)), human[1] + 4.0 * math.sin(aim + math.radians(8)))
        reader = CommandReader(stations=[Station("target", *target), Station("other", *other)])
        cmd, _ = _read(reader, _pointing_frames("point_right", human, aim, 6.0, rng))
        assert cmd is not None, f"trial {trial}: no go_to read in 6 s ({dict(reader.counts)})"
        if math.hypot(cmd.target_x - target[0], cmd.target_y - target[1]) < 1e-6:
            right += 1
        else:
            wrong += 1
    assert right >= 38, (right, wrong)


def test_a_clear_target_is_read_at_the_first_hold_and_an_unclear_one_later():
    rng = np.random.default_rng(7)
    human, aim = (3.0, 0.0), math.radians(100.0)
    alone = [Station("target", human[0] + 4.0 * math.cos(aim), human[1] + 4.0 * math.sin(aim))]
    cmd, at = _read(CommandReader(stations=alone), _pointing_frames("point_left", human, aim, 4.0, rng))
    assert cmd is not None and at == pytest.approx(0.5, abs=0.11)
    in_line = alone + [Station("behind", human[0] + 4.0 * math.cos(aim + 0.03), human[1] + 4.0 * math.sin(aim + 0.03))]
    reader = CommandReader(stations=in_line)
    cmd, at = _read(reader, _pointing_frames("point_left", human, aim, 4.0, rng))
    # 1.7 deg apart cannot be told: it waits the whole unclear_wait_s, then takes the nearer in angle (at the
    # debouncer's next repeat, once a second)
    wait = ReaderParams().unclear_wait_s
    assert cmd is not None and wait <= at <= wait + 1.05
    assert reader.counts["go_to target unclear (waiting for more frames)"] >= 1


def test_a_flickering_label_keeps_the_rays_of_her_pointing():
    """An unknown frame longer than the debouncer's dropout restarts its hold, not her pointing's rays."""
    rng = np.random.default_rng(9)
    human, aim = (3.0, 0.0), math.radians(-60.0)
    reader = CommandReader(stations=[Station("target", human[0] + 4 * math.cos(aim), human[1] + 4 * math.sin(aim))])
    frames = list(_pointing_frames("point_right", human, aim, 3.0, rng))
    hidden = np.asarray(frames[4].points)
    hidden[:, 3] = 0.0  # nobody visible for three frames
    for k in (4, 5, 6):
        frames[k] = PoseLandmarks(human="h", points=hidden.tolist(), width=INFO.width, height=INFO.height,
                                  source="sim", stamp=frames[k].stamp)
    for lm in frames[:10]:
        reader.update(lm, INFO, (0.0, 0.0, 0.0))
    assert len(reader.rays) == 7  # frames 0-3 and 7-9: the pause was shorter than the debouncer's max gap
