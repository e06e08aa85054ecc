"""Pose vocabulary: every named pose from simulated landmarks, debounce on stamps, pointing targets.

Landmarks come from the POSES joint angles through the stick-figure body model
(services.pose.skeleton) and a simulated robot camera, with per-person angle
jitter and body size, per-frame landmark noise, several positions and headings.
"""

from __future__ import annotations

import dataclasses
import math
import zlib

import numpy as np
import pytest

import services.pose.reader
import services.pose.service
import services.pose.skeleton
import services.pose.vocabulary
from services.pose.reader import CommandReader, ReaderParams
from services.pose.skeleton import BodyShape, human_landmarks, place_in_map, project_landmarks, skeleton_3d
from services.pose.vocabulary import (
    LEFT_SHOULDER,
    LEFT_WRIST,
    POSE_VARIANTS,
    POSES,
    RIGHT_SHOULDER,
    RIGHT_WRIST,
    ArmAngles,
    DebounceParams,
    Debouncer,
    PointingParams,
    PoseDef,
    Station,
    all_poses,
    classify_frame,
    pointing_target,
    pose_label,
)
from shared.camera import intrinsics_from_fov
from shared.messages import HumanCommand, MessageError, PoseLandmarks, decode, encode

CAMERA = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=1.0, tilt_down_rad=0.05)
FPS = 30.0
XY_NOISE = 0.003  # normalised image units (~2 px)
Z_NOISE = 0.005

EXPECTED = {name: "neutral" if p.command == "none" else pose_label(p.command, p.package)
            for name, p in all_poses().items()}

#: (distance [m], lateral [m], heading offset from facing the camera [rad], robot pose (x, y, yaw))
PLACES = [
    (3.0, 0.0, 0.0, (0.0, 0.0, 0.0)),
    (4.5, 0.8, 0.6, (1.0, -2.0, 0.7)),
    (2.6, -0.5, -0.6, (-3.0, 4.0, -2.5)),
]


def _jittered(pose: PoseDef, rng: np.random.Generator, deg: float) -> PoseDef:
    def j(arm: ArmAngles) -> ArmAngles:
        return ArmAngles(*(v + rng.normal(0.0, deg) for v in dataclasses.astuple(arm)))

    return PoseDef(j(pose.left), j(pose.right), pose.command, pose.package)


def _scaled_body(scale: float) -> BodyShape:
    base = BodyShape()
    return BodyShape(**{f.name: getattr(base, f.name) * scale for f in dataclasses.fields(BodyShape)})


def _scene(distance: float, lateral: float, heading_offset: float, robot: tuple[float, float, float]):
    """Map position and heading of a person ``distance`` ahead of the robot, turned by ``heading_offset``."""
    rx, ry, ryaw = robot
    c, s = math.cos(ryaw), math.sin(ryaw)
    hx, hy = rx + c * distance - s * lateral, ry + s * distance + c * lateral
    facing_robot = math.atan2(ry - hy, rx - hx)
    return hx, hy, facing_robot + heading_offset


def _stream(pose: PoseDef, place, rng, seconds: float = 1.2, shape: BodyShape | None = None):
    """Noisy landmark messages of one person holding ``pose`` for ``seconds`` of stamps."""
    distance, lateral, offset, robot = place
    hx, hy, heading = _scene(distance, lateral, offset, robot)
    base = human_landmarks(pose, hx, hy, heading, robot, CAMERA, shape=shape or BodyShape(), human="alice")
    clean = np.array(base.points)
    out = []
    for i in range(int(seconds * FPS) + 1):
        pts = clean.copy()
        pts[:, :2] += rng.normal(0.0, XY_NOISE, (33, 2))
        pts[:, 2] += rng.normal(0.0, Z_NOISE, 33)
        out.append(PoseLandmarks(human="alice", points=pts.tolist(), width=640, height=480, stamp=10.0 + i / FPS))
    return out, (hx, hy, heading)


def _run(reader: CommandReader, stream, robot) -> list[HumanCommand]:
    cmds = []
    for lm in stream:
        _, cmd = reader.update(lm, CAMERA, robot)
        if cmd is not None:
            cmds.append(cmd)
    return cmds


# --------------------------------------------------------------------------
# Each pose, end to end through the reader
# --------------------------------------------------------------------------


@pytest.mark.parametrize("place", PLACES, ids=["front", "right-turned", "left-turned"])
@pytest.mark.parametrize("name", sorted(all_poses()))
def test_each_pose_gives_its_command(name, place):
    rng = np.random.default_rng(zlib.crc32(f"{name}/{place[0]}".encode()))
    pose = _jittered(all_poses()[name], rng, deg=4.0)
    stream, (hx, hy, _) = _stream(pose, place, rng, seconds=1.2, shape=_scaled_body(rng.uniform(0.92, 1.06)))
    cmds = _run(CommandReader(), stream, place[3])
    if name == "neutral":
        assert cmds == []
        return
    assert cmds, f"{name}: no command in 1.2 s"
    first = cmds[0]
    expected = all_poses()[name]
    assert first.command == expected.command
    assert first.package == expected.package
    # it counted only after holding 0.5 s of stamps (the stop: its own, shorter hold), never before
    params = DebounceParams()
    hold = params.stop_hold_s if expected.command == "stop" else params.hold_s
    assert first.stamp - stream[0].stamp == pytest.approx(hold, abs=1.5 / FPS)
    assert 0.5 < first.confidence <= 1.0
    assert first.human == "alice"
    assert math.hypot(first.human_x - hx, first.human_y - hy) < 0.25, "human position off"
    if expected.command == "go_to":
        assert math.isfinite(first.target_x) and math.isfinite(first.target_y)
    else:
        assert math.isnan(first.target_x)


def test_poses_are_never_confused_per_frame():
    """Heavy per-person jitter (7 deg on every joint angle), headings +-40 deg, sizes, noise:
    a frame is either read as its own pose or as unknown, never as another pose."""
    rng = np.random.default_rng(7)
    for name, pose in all_poses().items():
        right = 0
        trials = 60
        for _ in range(trials):
            p = _jittered(pose, rng, deg=7.0)
            place = (rng.uniform(2.5, 5.0), rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.7),
                     (0.0, 0.0, rng.uniform(-3, 3)))
            stream, _ = _stream(p, place, rng, seconds=0.0, shape=_scaled_body(rng.uniform(0.9, 1.08)))
            label = classify_frame(np.array(stream[0].points)).label
            assert label in (EXPECTED[name], "unknown"), f"{name} read as {label}"
            right += label == EXPECTED[name]
        assert right >= 0.9 * trials, f"{name}: only {right}/{trials} frames recognised"


def test_left_and_right_are_the_persons_own():
    """MediaPipe convention: LEFT_* is the person's left; facing the camera it is on the image's right."""
    lm = human_landmarks("point_left", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA)
    pts = np.array(lm.points)
    assert pts[LEFT_SHOULDER, 0] > pts[RIGHT_SHOULDER, 0]
    assert pts[LEFT_WRIST, 0] > pts[LEFT_SHOULDER, 0] + 0.05  # the left arm reaches to the image right
    frame = classify_frame(pts)
    assert (frame.label, frame.pointing) == ("go_to", "left")
    # Seen from behind, the same pose is still the person's left arm.
    back = human_landmarks("point_left", 3.0, 0.0, 0.0, (0.0, 0.0, 0.0), CAMERA)
    bpts = np.array(back.points)
    assert bpts[LEFT_SHOULDER, 0] < bpts[RIGHT_SHOULDER, 0]
    assert classify_frame(bpts).pointing == "left"
    assert classify_frame(np.array(
        human_landmarks("point_right", 3.0, 0.0, math.pi, (0, 0, 0), CAMERA).points)).pointing == "right"


def test_image_y_grows_downwards():
    lm = np.array(human_landmarks("stop", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA).points)
    assert lm[LEFT_WRIST, 1] < lm[0, 1] < lm[LEFT_SHOULDER, 1]  # raised wrists are above (smaller y than) the nose
    # Without the hips the classifier takes "up" from the image, where y grows downwards.
    no_hips = lm.copy()
    no_hips[[23, 24], 3] = 0.0
    assert classify_frame(no_hips).label == "stop"
    flipped = no_hips.copy()
    flipped[:, 1] = 1.0 - flipped[:, 1]  # upside down: the hands now hang below the shoulders
    assert classify_frame(flipped).label != "stop"


def test_hidden_arm_gives_no_command():
    lm = np.array(human_landmarks("stop", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA).points)
    lm[RIGHT_WRIST, 3] = 0.1
    frame = classify_frame(lm)
    assert frame.label == "unknown" and frame.command == "none" and "not seen" in frame.reason


def test_out_of_view_person_gives_no_command():
    # A person much closer than the camera can frame: wrists leave the image, their visibility is 0.
    lm = human_landmarks("stop", 0.8, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA)
    assert classify_frame(np.array(lm.points)).label == "unknown"


def test_classify_rejects_wrong_shape():
    with pytest.raises(ValueError, match="33 x 4"):
        classify_frame(np.zeros((32, 4)))


# --------------------------------------------------------------------------
# Pointing
# --------------------------------------------------------------------------


@pytest.mark.parametrize("place", PLACES, ids=["front", "right-turned", "left-turned"])
@pytest.mark.parametrize("name", ["point_left", "point_right"])
def test_pointing_floor_target_matches_the_true_ray(name, place):
    rng = np.random.default_rng(3)
    pose = POSES[name]
    stream, (hx, hy, heading) = _stream(pose, place, rng, seconds=1.0)
    truth_pts = place_in_map(skeleton_3d(pose), hx, hy, heading)
    sh, wr = (LEFT_SHOULDER, LEFT_WRIST) if name == "point_left" else (RIGHT_SHOULDER, RIGHT_WRIST)
    truth = pointing_target(truth_pts[sh], truth_pts[wr] - truth_pts[sh])
    assert truth.kind == "floor"
    cmds = _run(CommandReader(), stream, place[3])
    assert cmds and cmds[0].command == "go_to"
    # ~4 m away along a ray read from 2-px-noisy landmarks: within 0.6 m
    err = math.hypot(cmds[0].target_x - truth.x, cmds[0].target_y - truth.y)
    assert err < 0.6, f"floor target {err:.2f} m off"


def test_pointing_selects_the_station_nearest_the_ray():
    place = PLACES[1]
    rng = np.random.default_rng(5)
    stream, (hx, hy, heading) = _stream(POSES["point_right"], place, rng, seconds=1.0)
    truth_pts = place_in_map(skeleton_3d(POSES["point_right"]), hx, hy, heading)
    d = truth_pts[RIGHT_WRIST] - truth_pts[RIGHT_SHOULDER]
    bearing = math.atan2(d[1], d[0])
    # one station 6 m along the true ray, decoys 40 deg either side and one behind the person
    def at(angle: float, r: float) -> tuple[float, float]:
        return hx + r * math.cos(angle), hy + r * math.sin(angle)

    stations = [Station("dock", *at(bearing, 6.0)), Station("left", *at(bearing + 0.7, 6.0)),
                Station("right", *at(bearing - 0.7, 6.0)), Station("behind", *at(bearing + math.pi, 3.0))]
    cmds = _run(CommandReader(ReaderParams(), stations), stream, place[3])
    assert cmds and (cmds[0].target_x, cmds[0].target_y) == pytest.approx(at(bearing, 6.0))


def test_pointing_target_pure_cases():
    st = [Station("a", 4.0, 0.3), Station("b", -4.0, 0.0)]
    assert pointing_target((0, 0, 1.4), (1, 0, -0.1), st).station == "a"
    assert pointing_target((0, 0, 1.4), (-1, 0, -0.1), st).station == "b"
    assert pointing_target((0, 0, 1.4), (0, 1, -0.3), st).kind == "floor"  # no station that way
    assert pointing_target((0, 0, 1.4), (0, 1, 0.3), st).kind == "none"  # upwards, no station
    assert pointing_target((0, 0, 1.4), (0, 0, -1), st).kind == "none"  # straight down has no bearing
    assert pointing_target((0, 0), (1, 0.02), st).station == "a"  # a 2D ray selects stations only
    assert pointing_target((0, 0), (0, 1), st).kind == "none"
    assert pointing_target((0, 0, 1.4), (1, 0, -0.001), (), PointingParams(max_range_m=5.0)).kind == "none"  # too far
    floor_first = PointingParams(prefer_station=False)
    assert pointing_target((0, 0, 1.4), (1, 0, -0.35), st, floor_first).kind == "floor"
    assert pointing_target((0, 0, 1.4), (float("nan"), 0, -0.3), st).kind == "none"


def test_a_near_station_is_allowed_the_angle_her_misplaced_position_makes():
    # 25 deg off the ray: beyond the arm's 15 deg, but a station 1.2 m from her is off that much when the
    # observer places her 0.35 m aside; the same angle 6 m away is another direction
    def at(deg, dist):
        return Station(f"{dist}", dist * math.cos(math.radians(deg)), dist * math.sin(math.radians(deg)))

    ray = ((0.0, 0.0, 1.4), (1.0, 0.0, -0.3))
    assert pointing_target(*ray, [at(25.0, 1.2)]).kind == "station"
    assert pointing_target(*ray, [at(25.0, 6.0)]).kind == "floor"
    assert pointing_target(*ray, [at(25.0, 1.2)], PointingParams(position_error_m=0.0)).kind == "floor"
    # of two candidates, the one nearer the ray for its distance: 10 deg at 6 m beats 20 deg at 1.2 m
    assert pointing_target(*ray, [at(20.0, 1.2), at(10.0, 6.0)]).station == "6.0"
    assert pointing_target(*ray, [at(12.0, 1.2), at(10.0, 6.0)]).station == "1.2"


def test_go_to_without_geometry_is_not_issued():
    rng = np.random.default_rng(1)
    stream, _ = _stream(POSES["point_left"], PLACES[0], rng, seconds=1.0)
    reader = CommandReader()
    cmds = [c for lm in stream if (c := reader.update(lm, None, None)[1]) is not None]  # no camera info, no pose
    assert cmds == [] and reader.counts["go_to without target"] >= 1
    # other commands still go out, with an unknown (NaN) human position
    stream, _ = _stream(POSES["stop"], PLACES[0], rng, seconds=1.0)
    reader = CommandReader()
    cmds = [c for lm in stream if (c := reader.update(lm)[1]) is not None]
    assert cmds and cmds[0].command == "stop" and math.isnan(cmds[0].human_x)


# --------------------------------------------------------------------------
# Debounce: 0.5 s of message stamps
# --------------------------------------------------------------------------


def test_debounce_needs_half_a_second_of_stamps():
    rng = np.random.default_rng(2)
    stream, _ = _stream(POSES["follow_me"], PLACES[0], rng, seconds=2.0)
    short = [lm for lm in stream if lm.stamp - stream[0].stamp < 0.48]
    assert _run(CommandReader(), short, PLACES[0][3]) == []
    cmds = _run(CommandReader(), stream, PLACES[0][3])
    # first after 0.5 s, then repeated once a second while held
    assert [round(c.stamp - stream[0].stamp, 1) for c in cmds] == [0.5, 1.5]


def test_the_stop_counts_after_its_own_shorter_hold():
    rng = np.random.default_rng(2)
    stream, _ = _stream(POSES["stop"], PLACES[0], rng, seconds=2.0)
    hold = DebounceParams().stop_hold_s
    short = [lm for lm in stream if lm.stamp - stream[0].stamp < hold - 0.02]
    assert _run(CommandReader(), short, PLACES[0][3]) == []
    cmds = _run(CommandReader(), stream, PLACES[0][3])
    assert [round(c.stamp - stream[0].stamp, 1) for c in cmds] == [round(hold, 1), round(hold + 1.0, 1)]


def test_debounce_uses_stamps_not_the_wall_clock():
    # 2 s of stamps fed in a few milliseconds of wall time: it fires; 0.4 s fed slowly would not.
    deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None))
    fired = [deb.update(100.0 + 0.05 * i, "stop") for i in range(40)]
    assert sum(f is not None for f in fired) == 2  # t = 0.5 and the 1 s repeat
    assert fired[10] is not None and fired[10].held_s == pytest.approx(0.5) and fired[10].first
    assert fired[30] is not None and not fired[30].first


def test_debounce_resets_on_another_pose_a_gap_or_old_stamps():
    deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None, max_gap_s=0.3))
    for t in (0.0, 0.1, 0.2, 0.3):
        assert deb.update(t, "stop") is None
    assert deb.update(0.35, "follow_me") is None  # another pose restarts
    for t in (0.6, 0.8, 1.0, 1.05):
        assert deb.update(t, "stop") is None  # at most 0.45 s held since 0.6, not yet
    assert deb.update(1.1, "stop") is not None
    deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None, max_gap_s=0.3))
    assert deb.update(0.0, "stop") is None and deb.update(0.2, "stop") is None
    assert deb.update(0.6, "stop") is None  # 0.4 s silence > max_gap: restarts at 0.6
    assert deb.update(0.8, "stop") is None and deb.update(1.0, "stop") is None
    assert deb.update(1.1, "stop") is not None
    assert deb.update(0.5, "stop") is None and deb.out_of_order == 1
    deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None, max_dropout_s=0.2))
    assert deb.update(0.0, "stop") is None
    assert deb.update(0.1, "unknown") is None and deb.update(0.2, "unknown") is None  # brief dropout
    assert deb.update(0.5, "stop") is not None
    deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None, max_dropout_s=0.2))
    assert deb.update(0.0, "stop") is None
    assert deb.update(0.3, "unknown") is None  # a 0.3 s dropout breaks the hold
    assert deb.update(0.5, "stop") is None and deb.update(1.0, "stop") is not None


def test_neutral_is_never_emitted():
    deb = Debouncer()
    assert all(deb.update(0.1 * i, "neutral") is None for i in range(50))


# --------------------------------------------------------------------------
# Messages and the documented examples
# --------------------------------------------------------------------------


def test_wrong_landmark_count_does_not_decode():
    import msgpack

    lm = human_landmarks("stop", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA)
    body = msgpack.unpackb(encode(lm))
    body["points"] = body["points"][:17]
    with pytest.raises(MessageError, match="needs 33 points, got 17"):
        decode(msgpack.packb(body), PoseLandmarks)
    reader = CommandReader()
    with pytest.raises(ValueError, match="33 x 4"):
        reader.update(PoseLandmarks(points=lm.points[:17]))


def test_projection_round_trip():
    """landmarks_to_optical inverts project_landmarks: the person is found where they stand."""
    lm = human_landmarks("follow_me", 4.0, 1.0, 2.5, (0.5, 0.2, 0.1), CAMERA)
    assert all(p[3] == 1.0 for p in lm.points)
    reader = CommandReader(ReaderParams(debounce=DebounceParams(hold_s=0.1)))
    cmd = None
    for i in range(5):
        lm.stamp = 0.05 * i
        cmd = reader.update(lm, CAMERA, (0.5, 0.2, 0.1))[1] or cmd
    # within 1 cm: the ankles' mid-pixel is not exactly the pixel of the ankles' 3D mid-point (perspective)
    assert cmd is not None and (cmd.human_x, cmd.human_y) == pytest.approx((4.0, 1.0), abs=0.01)


def test_project_landmarks_behind_camera_is_invisible():
    pts = place_in_map(skeleton_3d(POSES["neutral"]), -3.0, 0.0, 0.0)
    lm = project_landmarks(pts, (0.0, 0.0, 0.0), CAMERA)
    lm.validate()
    assert all(p[3] == 0.0 for p in lm.points)
    assert classify_frame(np.array(lm.points)).label == "unknown"


def test_every_named_pose_is_documented():
    names = {"neutral", "point_left", "point_right", "follow_messenger", "follow_me",
             "package_1", "package_2", "package_3", "stop"}
    assert set(POSES) == names
    assert set(POSES).isdisjoint(POSE_VARIANTS)
    doc = services.pose.vocabulary.__doc__
    assert all(f"``{name}``" in doc for name in all_poses())



def test_pose_pictures_are_drawn(tmp_path):
    """The README pictures come from this script; it fails if a drawn pose is not read as its own command."""
    from services.pose import draw_vocabulary

    assert draw_vocabulary.main(["--out", str(tmp_path)]) == 0
    import cv2

    for name in all_poses():
        img = cv2.imread(str(tmp_path / f"{name}.png"))
        assert img is not None and img.shape == (420, 320, 3) and (img < 128).any()
    assert cv2.imread(str(tmp_path / "vocabulary.png")).shape == (420 * 3, 320 * 4, 3)


def test_camera_info_of_another_image_size_is_not_used_for_geometry():
    lm = human_landmarks("stop", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), CAMERA)
    lm.width, lm.height = 1280, 960  # landmarks from a bigger image than the camera info says
    reader = CommandReader()
    cmds = []
    for i in range(20):
        lm.stamp = i / 30
        cmds += [c for c in [reader.update(lm, CAMERA, (0.0, 0.0, 0.0))[1]] if c is not None]
    assert cmds and cmds[0].command == "stop" and math.isnan(cmds[0].human_x)
    assert reader.counts["landmark image size differs from camera info"] == 20
