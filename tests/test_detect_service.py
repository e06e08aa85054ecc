"""waggle detect as a service: the frame split between workers, takeover, and bad input (in-process bus and zenoh)."""

from __future__ import annotations

import collections
import importlib.util
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from services.detect.backends import Detector
from services.detect.postprocess import PostParams, check_rgb
from services.detect.service import DetectService, main
from shared import keys
from shared.messages import Box, Detections, Image, decode, encode
from shared.procs import stop_process
from shared.service import InProcessBus

ROBOT = "r1"
SMALL = np.zeros((48, 64, 3), np.uint8)


class FakeDetector(Detector):
    """One box per frame; optionally fails on frames whose first pixel is 255."""

    def __init__(self) -> None:
        self.names = ["messenger"]
        self.params = PostParams()
        self.calls = 0

    def detect(self, rgb):
        check_rgb(rgb)
        self.calls += 1
        if rgb[0, 0, 0] == 255:
            raise RuntimeError("model exploded")
        return [Box(label="messenger", score=0.9, x1=1, y1=2, x2=10, y2=20)]


def frame(seq: int, rgb=SMALL) -> bytes:
    return encode(Image.from_array(rgb, "rgb8", frame_seq=seq, stamp=seq / 30.0))


class Collector:
    def __init__(self, bus: InProcessBus) -> None:
        self.by_seq: dict[int, list[str]] = collections.defaultdict(list)
        self.lock = threading.Condition()
        bus.transport().subscribe(keys.detections(ROBOT), self._on)

    def _on(self, _key, payload):
        msg = decode(payload, Detections)
        with self.lock:
            self.by_seq[msg.frame_seq].append(msg.worker)
            self.lock.notify_all()

    def wait_for(self, seq: int, timeout_s: float) -> bool:
        """Block until frame ``seq``'s detections arrived (True) or ``timeout_s`` passed (False)."""
        with self.lock:
            return self.lock.wait_for(lambda: seq in self.by_seq, timeout=timeout_s)


def test_two_workers_split_every_frame_exactly_once_and_take_over():
    bus = InProcessBus()
    out = Collector(bus)
    camera = bus.transport()
    a = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="wa")
    b = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="wb")
    assert a.share.members == b.share.members == ("wa", "wb")
    for seq in range(100):
        camera.publish(keys.rgb(ROBOT), frame(seq))
        a.step()
        b.step()
    assert sorted(out.by_seq) == list(range(100))
    assert all(len(w) == 1 for w in out.by_seq.values())
    assert {out.by_seq[s][0] for s in range(0, 100, 2)} == {"wa"}
    assert {out.by_seq[s][0] for s in range(1, 100, 2)} == {"wb"}
    assert a.processed == b.processed == 50
    assert a.skipped_not_mine == 50

    a.close()  # worker a dies: its liveliness token goes
    assert b.share.members == ("wb",)
    for seq in range(100, 140):
        camera.publish(keys.rgb(ROBOT), frame(seq))
        b.step()
    assert all(out.by_seq[s] == ["wb"] for s in range(100, 140))

    c = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="wc")  # a newcomer joins the share
    assert b.share.members == c.share.members == ("wb", "wc")
    for seq in range(140, 160):
        camera.publish(keys.rgb(ROBOT), frame(seq))
        b.step()
        c.step()
    assert all(len(out.by_seq[s]) == 1 for s in range(140, 160))
    assert {out.by_seq[s][0] for s in range(140, 160, 2)} == {"wb"}
    b.close()
    c.close()


def test_overloaded_worker_keeps_its_newest_frame_and_never_takes_others():
    bus = InProcessBus()
    out = Collector(bus)
    camera = bus.transport()
    a = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="wa")
    b = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="wb")
    for seq in range(6):  # nobody steps: frames pile up
        camera.publish(keys.rgb(ROBOT), frame(seq))
    a.step()
    b.step()
    assert out.by_seq == {4: ["wa"], 5: ["wb"]}
    assert a.rejects["dropped own frame (overloaded)"] == 2
    assert b.rejects["dropped own frame (overloaded)"] == 2
    a.close()
    b.close()


def test_threaded_run_loops_process_each_frame_once():
    bus = InProcessBus()
    out = Collector(bus)
    camera = bus.transport()
    workers = [DetectService(bus.transport(), ROBOT, FakeDetector(), worker=f"w{i}") for i in range(3)]
    threads = [threading.Thread(target=w.run, kwargs={"idle_timeout_s": 0.01}, daemon=True) for w in workers]
    for t in threads:
        t.start()
    # Each frame is sent once the previous one came out, so no worker can fall behind and drop its own
    # (that is the overload test's subject): what is left to check is the threads' split, not their speed.
    for seq in range(90):
        camera.publish(keys.rgb(ROBOT), frame(seq))
        assert out.wait_for(seq, timeout_s=10.0), f"frame {seq} never came out of the threaded workers"
    for w in workers:
        w.stop()
    for t in threads:
        t.join(timeout=10.0)
    assert not any(t.is_alive() for t in threads)
    assert sorted(out.by_seq) == list(range(90))
    assert all(len(v) == 1 for v in out.by_seq.values())
    assert {w.processed for w in workers} == {30}  # three live workers own every third frame each
    assert not any(w.rejects for w in workers), [dict(w.rejects) for w in workers]


def test_bad_frames_are_counted_and_never_crash():
    bus = InProcessBus()
    out = Collector(bus)
    camera = bus.transport()
    svc = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="w0")
    camera.publish(keys.rgb(ROBOT), b"\x00garbage")
    svc.step()
    depth = Image.from_array(np.zeros((4, 4), np.uint16), "depth_mm", frame_seq=1)
    camera.publish(keys.rgb(ROBOT), encode(depth))
    svc.step()
    boom = np.zeros((8, 8, 3), np.uint8)
    boom[0, 0, 0] = 255
    camera.publish(keys.rgb(ROBOT), frame(2, boom))
    svc.step()
    camera.publish(keys.rgb(ROBOT), frame(3))
    svc.step()
    assert svc.rejects["bad Image"] == 1
    assert svc.rejects["not an rgb8 image"] == 1
    assert svc.rejects["inference failed"] == 1
    assert list(out.by_seq) == [3]
    msg_boxes = svc.processed
    assert msg_boxes == 1
    svc.close()


def test_service_without_a_model_keeps_running_and_counts(tmp_path):
    bus = InProcessBus()
    out = Collector(bus)
    camera = bus.transport()
    svc = DetectService(bus.transport(), ROBOT, None, worker="w0", load_error="x.onnx is not a model")
    for seq in range(3):
        camera.publish(keys.rgb(ROBOT), frame(seq))
        svc.step()
    assert out.by_seq == {}
    assert svc.rejects["model load failed"] == 1
    assert svc.rejects["no model loaded"] == 3
    assert svc.status().rejected["no model loaded"] == 3
    svc.close()


def test_detections_carry_frame_identity():
    bus = InProcessBus()
    got = []
    bus.transport().subscribe(keys.detections(ROBOT), lambda k, p: got.append(decode(p, Detections)))
    svc = DetectService(bus.transport(), ROBOT, FakeDetector(), worker="w7")
    bus.transport().publish(keys.rgb(ROBOT), frame(42))
    svc.step()
    (msg,) = got
    assert (msg.frame_seq, msg.worker, msg.width, msg.height) == (42, "w7", 64, 48)
    assert msg.frame_stamp == pytest.approx(42 / 30.0) and msg.stamp == msg.frame_stamp
    assert [b.label for b in msg.boxes] == ["messenger"]
    svc.close()


def test_cli_rejects_bad_flags(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--robot", "r1", "--conf", "2"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["--robot", "r1", "--backend", "caffe"])
    assert exc.value.code == 2


# ---------------------------------------------------------------- real zenoh, real processes


@pytest.mark.skipif(importlib.util.find_spec("onnx") is None, reason="onnx package builds the tiny model")
def test_zenoh_two_processes_split_and_takeover_within_1s(tmp_path, free_port):
    import zenoh

    from services.detect.tinymodels import write_tiny_onnx
    from shared.zenoh_config import ZenohSettings

    model = write_tiny_onnx(tmp_path / "tiny.onnx", [[32, 32, 16, 16, 0.9, 0.9]], names=["messenger"])
    endpoint = f"tcp/127.0.0.1:{free_port}"
    session = zenoh.open(ZenohSettings(listen=[endpoint], multicast=False).to_config())
    by_seq: dict[int, list[str]] = collections.defaultdict(list)
    seen_at: dict[int, float] = {}
    lock = threading.Condition()

    def on_det(sample):
        msg = decode(sample.payload.to_bytes(), Detections)
        with lock:
            by_seq[msg.frame_seq].append(msg.worker)
            lock.notify_all()

    def came_out(seqs, timeout_s=10.0) -> bool:
        """Wait until every frame in ``seqs`` has detections; False if some still have none after ``timeout_s``."""
        with lock:
            return lock.wait_for(lambda: all(s in by_seq for s in seqs), timeout=timeout_s)

    sub = session.declare_subscriber(keys.detections(ROBOT), on_det)
    pub = session.declare_publisher(keys.rgb(ROBOT))
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    logs = {w: open(tmp_path / f"{w}.log", "wb") for w in ("wa", "wb")}  # noqa: SIM115 - closed in finally
    procs = {w: subprocess.Popen([sys.executable, "-m", "shared.cli", "detect", "--robot", ROBOT, "--worker", w,
                                  "--connect", endpoint, "--no-multicast", "--backend", "onnx", "--model", str(model)],
                                 env=env, stdout=subprocess.DEVNULL, stderr=logs[w])
             for w in ("wa", "wb")}
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            alive = {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in
                     session.liveliness().get(keys.alive_pattern(ROBOT, "detect"), timeout=1.0) if r.ok is not None}
            if alive >= {"wa", "wb"}:
                break
            time.sleep(0.2)
        else:
            pytest.fail("detect workers did not come up: " + " | ".join(
                (tmp_path / f"{w}.log").read_text(errors="replace")[-2000:] for w in procs))
        time.sleep(1.0)  # both have seen each other's token

        period = 0.04  # 25 Hz camera
        seq = 0

        def send(n):
            nonlocal seq
            for _ in range(n):
                pub.put(frame(seq))
                seen_at[seq] = time.monotonic()
                seq += 1
                time.sleep(period)

        send(50)
        came_out(range(50))  # the assert below names any frame that did not
        with lock:
            steady = {s: list(by_seq.get(s, [])) for s in range(50)}
        assert all(len(w) == 1 for w in steady.values()), {s: w for s, w in steady.items() if len(w) != 1}
        assert {steady[s][0] for s in range(50)} == {"wa", "wb"}

        procs["wa"].send_signal(signal.SIGKILL)
        t_kill = time.monotonic()
        first_after_kill = seq
        send(50)  # 2 s
        assert came_out([seq - 1]), "the survivor never processed the last frame"  # it works in order
        with lock:
            after = {s: list(by_seq.get(s, [])) for s in range(first_after_kill, seq)}
        missed = [s for s, w in after.items() if not w]
        takeover_s = (seen_at[max(missed)] - t_kill + period) if missed else 0.0
        print(f"zenoh takeover: last unprocessed frame {takeover_s:.3f} s after the kill")
        assert takeover_s <= 1.0, f"frames unprocessed until {takeover_s:.2f} s after the kill: {missed}"
        assert all(w == ["wb"] for s, w in after.items() if w), "only the survivor may process after the kill"
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs.values():
            stop_process(p, grace_s=5.0, signum=None)
        for f in logs.values():
            f.close()
        sub.undeclare()
        pub.undeclare()
        session.close()
