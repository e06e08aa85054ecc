"""Wire protocol: round-trips of every message type and fuzzing of every decoder."""

import math

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shared import messages as m

ALL_TYPES = sorted(m.message_types().values(), key=lambda c: c.__name__)


def samples() -> dict:
    """A valid, non-default instance of each message type, by name."""
    return {
        "Image": m.Image.from_array(np.arange(24, dtype=np.uint8).reshape(2, 4, 3), "rgb8", frame_seq=7),
        "CameraInfo": m.CameraInfo(fx=600.0, fy=600.0, cx=320.0, cy=240.0, mount_height_m=0.9, tilt_down_rad=0.26,
                                   has_depth=True),
        "CmdVel": m.CmdVel(linear=0.2, angular=-1.0),
        "Odometry": m.Odometry(x=1.0, y=-2.0, yaw=0.5, linear=0.1),
        "Pose2D": m.Pose2D(x=3.0, y=4.0, yaw=-1.0, name="package"),
        "SimPoses": m.SimPoses(poses=[m.Pose2D(x=1.0, name="a"), m.Pose2D(y=2.0, name="b")]),
        "Clock": m.Clock(real_time_factor=4.0),
        "Box": m.Box(label="messenger", score=0.9, x1=1.0, y1=2.0, x2=30.0, y2=40.0),
        "Detections": m.Detections(frame_seq=3, width=640, height=480, boxes=[m.Box(label="person", x2=5.0, y2=5.0)]),
        "TrackEstimate": m.TrackEstimate(label="messenger", x=2.0, y=0.1, covariance=[0.1] * 16),
        "GestureTrace": m.GestureTrace(t=[0.0, 0.1, 0.2], x=[1.0, 1.1, 1.2], y=[0.0, 0.0, 0.1], t_start=0.0, t_end=0.2),
        "Classification": m.Classification(shape="triangle", confidence=0.9, extent=0.42, method="paper",
                                           trace=m.GestureTrace(t=[0.0], x=[1.0], y=[2.0])),
        "Goal": m.Goal(x=1.0, y=2.0, r_m=3.0, theta_rad=0.5, duration_s=24.0),
        "PoseLandmarks": m.PoseLandmarks(human="h1", points=[[0.5, 0.5, 0.0, 0.9]] * 33),
        "HumanCommand": m.HumanCommand(command="stop", confidence=0.8, human_x=1.0, human_y=2.0),
        "BehaviourState": m.BehaviourState(state="going_to_goal", detail="x"),
        "GestureProgress": m.GestureProgress(shape="triangle", phase="side 2", fraction=0.5),
        "Collision": m.Collision(a="package", b="wall", impulse=0.3),
        "HumanControl": m.HumanControl(human="alice", body="stop", x=1.0, y=2.0),
        "ServiceStatus": m.ServiceStatus(robot="r1", service="classify", worker="w", rejected={"bad": 2}),
        "LaserScan": m.LaserScan(angle_min_rad=-math.pi, angle_increment_rad=math.pi / 180, range_min_m=0.12,
                                 range_max_m=3.5, ranges=[0.0, 1.25, 3.4]),
    }


def example(cls):
    """The sample of ``cls``, with a sequence number and stamp."""
    msg = samples()[cls.__name__]
    msg.seq, msg.stamp = 11, 12.5
    return msg


def test_every_type_has_an_example():
    missing = {c.__name__ for c in ALL_TYPES} - set(samples())
    assert not missing, f"message types without a sample here: {sorted(missing)}"
    for cls in ALL_TYPES:
        assert type(example(cls)) is cls


@pytest.mark.parametrize("cls", ALL_TYPES, ids=lambda c: c.__name__)
def test_round_trip(cls):
    msg = example(cls)
    out = m.decode(m.encode(msg), cls)
    a, b = m._to_plain(out), m._to_plain(msg)
    # NaN != NaN, so compare through repr of the plain form
    assert repr(a) == repr(b)
    assert out.seq == 11 and out.stamp == 12.5


def test_image_round_trip_arrays():
    depth = (np.random.default_rng(0).random((4, 5)) * 5000).astype(np.uint16)
    out = m.decode(m.encode(m.Image.from_array(depth, "depth_mm")), m.Image)
    np.testing.assert_array_equal(out.to_array(), depth)
    assert out.dtype == "uint16"


def _raw(cls, **overrides):
    body = m._to_plain(example(cls))
    body.update(overrides)
    body.setdefault("_t", cls.__name__)
    body.setdefault("_v", m.SCHEMA_VERSION)
    return msgpack.packb(body, use_bin_type=True)


@pytest.mark.parametrize("payload, cls, fragment", [
    (lambda: _raw(m.CmdVel, linear=float("nan")), m.CmdVel, "not finite"),
    (lambda: _raw(m.CmdVel, linear="fast"), m.CmdVel, "expected a number"),
    (lambda: _raw(m.CmdVel, linear=1e6), m.CmdVel, "not plausible"),
    (lambda: _raw(m.CmdVel, _v=99), m.CmdVel, "schema version"),
    (lambda: _raw(m.CmdVel, _t="Goal"), m.CmdVel, "payload is a 'Goal'"),
    (lambda: _raw(m.Image, data=b"short"), m.Image, "bytes"),
    (lambda: _raw(m.Image, shape=[2, 4]), m.Image, "dims"),
    (lambda: _raw(m.Image, encoding="jpeg"), m.Image, "unknown encoding"),
    (lambda: _raw(m.PoseLandmarks, points=[[0.5, 0.5, 0.0, 0.9]] * 32), m.PoseLandmarks, "33 points"),
    (lambda: _raw(m.GestureTrace, t=[0.2, 0.1, 0.0]), m.GestureTrace, "not sorted"),
    (lambda: _raw(m.GestureTrace, x=[1.0]), m.GestureTrace, "differ in length"),
    (lambda: _raw(m.Box, x2=-5.0), m.Box, "out of order"),
    (lambda: _raw(m.Classification, shape="hexagon"), m.Classification, "hexagon"),
    (lambda: msgpack.packb({"_t": "CmdVel", "_v": m.SCHEMA_VERSION}), m.CmdVel, "missing field"),
    (lambda: msgpack.packb([1, 2, 3]), m.CmdVel, "msgpack map"),
    (lambda: b"\xc1", m.CmdVel, "msgpack map"),
])
def test_bad_payloads_raise_one_typed_error(payload, cls, fragment):
    with pytest.raises(m.MessageError, match=fragment):
        m.decode(payload(), cls)


def test_nan_only_where_allowed():
    est = m.TrackEstimate()  # map_x/map_y default to NaN meaning "no map pose"
    out = m.decode(m.encode(est), m.TrackEstimate)
    assert math.isnan(out.map_x)
    with pytest.raises(m.MessageError, match="not finite"):
        m.decode(_raw(m.TrackEstimate, x=float("nan")), m.TrackEstimate)


def test_encode_refuses_invalid_messages():
    with pytest.raises(m.MessageError):
        m.encode(m.CmdVel(linear=100.0))


@settings(max_examples=150, deadline=None)
@given(data=st.binary(max_size=512), cls=st.sampled_from(ALL_TYPES))
def test_fuzz_random_bytes(data, cls):
    try:
        m.decode(data, cls)
    except m.MessageError:
        pass


plain = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-(2**63), max_value=2**64 - 1) | st.floats()
    | st.text(max_size=8) | st.binary(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12,
)


@settings(max_examples=150, deadline=None)
@given(cls=st.sampled_from(ALL_TYPES), field=st.data(), value=plain)
def test_fuzz_structured_field_values(cls, field, value):
    """Valid envelopes with one field replaced by arbitrary data: MessageError or a valid message."""
    names = [f for f in m._to_plain(example(cls))]
    name = field.draw(st.sampled_from(names))
    try:
        msg = m.decode(_raw(cls, **{name: value}), cls)
    except m.MessageError:
        return
    msg.validate()


@pytest.mark.parametrize("payload, cls, text", [
    # the path to a misfit is built on the way out; it must read as it always did
    (lambda: _raw(m.Detections, boxes=[m._to_plain(m.Box()), {**m._to_plain(m.Box()), "score": "high"}]),
     m.Detections, "Detections.boxes[1].score: expected a number, got str"),
    (lambda: _raw(m.LaserScan, ranges=[1.0, 2.0, float("inf")]), m.LaserScan, "LaserScan.ranges[2]: not finite"),
    (lambda: _raw(m.LaserScan, ranges=[1.0, True]), m.LaserScan, "LaserScan.ranges[1]: expected a number, got bool"),
    (lambda: _raw(m.SimPoses, poses=[7]), m.SimPoses, "SimPoses.poses[0]: expected a map"),
    (lambda: _raw(m.ServiceStatus, rejected={"bad": "many"}), m.ServiceStatus,
     "ServiceStatus.rejected.bad: expected an integer, got str"),
    (lambda: _raw(m.PoseLandmarks, points=[[0.5, 0.5, 0.0, float("nan")]] * 33), m.PoseLandmarks,
     "PoseLandmarks.points[0][3]: not finite"),
])
def test_a_misfit_names_its_path(payload, cls, text):
    with pytest.raises(m.MessageError) as err:
        m.decode(payload(), cls)
    assert str(err.value) == text


def test_float_lists_take_ints_and_keep_values_and_a_scan_validates_its_ranges():
    scan = m.LaserScan(angle_min_rad=-1.0, angle_increment_rad=0.01, range_min_m=0.1, range_max_m=6.0,
                       ranges=[0.0, 1.25, 3])
    out = m.decode(m.encode(scan), m.LaserScan)
    assert out.ranges == [0.0, 1.25, 3.0] and all(type(r) is float for r in out.ranges)
    for bad in ([1.0, "2.0"], [1.0, -0.5], [1.0, 9.5], [[1.0], [2.0]]):
        with pytest.raises(m.MessageError, match="ranges must be finite"):
            m.LaserScan(angle_min_rad=-1.0, angle_increment_rad=0.01, range_min_m=0.1, range_max_m=6.0,
                        ranges=bad).validate()


def test_the_codec_benchmark_round_trips_its_examples(capsys):
    from shared import codec_bench

    for msg in codec_bench.examples():
        assert m.decode(m.encode(msg), type(msg)) == msg
    assert codec_bench.main(["--runs", "2"]) == 0
    assert "LaserScan" in capsys.readouterr().out
