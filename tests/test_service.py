"""The service base over the in-process bus: inboxes, rejects, status, liveliness."""

import logging

import pytest

from shared import keys
from shared.messages import CmdVel, Odometry, ServiceStatus, decode
from shared.service import InProcessBus, RateLimitedLog, Service
from shared.zenoh_config import ZenohSettings


@pytest.fixture
def bus():
    return InProcessBus()


def make(bus, name="svc", worker="w0"):
    return Service(bus.transport(), robot="r1", name=name, worker=worker)


def test_latest_keeps_only_the_newest(bus):
    svc = make(bus)
    inbox = svc.latest(keys.odom("r1"), Odometry)
    for i in range(5):
        svc.publish(keys.odom("r1"), Odometry(x=float(i)))
    assert inbox.take().x == 4.0
    assert inbox.take() is None


def test_queue_is_bounded_and_counts_drops(bus):
    svc = make(bus)
    inbox = svc.queue(keys.cmd_vel("r1"), CmdVel, maxlen=3)
    for i in range(5):
        svc.publish(keys.cmd_vel("r1"), CmdVel(linear=i / 10))
    assert [m.linear for m in inbox.drain()] == [0.2, 0.3, 0.4]
    assert inbox.dropped == 2
    assert svc.status().rejected["dropped CmdVel"] == 2


def test_bad_input_is_counted_and_never_delivered(bus):
    svc = make(bus)
    inbox = svc.queue(keys.cmd_vel("r1"), CmdVel)
    raw = bus.transport()
    raw.publish(keys.cmd_vel("r1"), b"\x00garbage")
    svc.publish(keys.cmd_vel("r1"), CmdVel(linear=0.1))
    assert [m.linear for m in inbox.drain()] == [0.1]
    assert svc.rejects == {"bad CmdVel": 1}


def test_invalid_output_is_not_sent(bus):
    svc = make(bus)
    inbox = svc.queue(keys.cmd_vel("r1"), CmdVel)
    svc.publish(keys.cmd_vel("r1"), CmdVel(linear=float("nan")))
    assert inbox.drain() == []
    assert svc.rejects["refused to publish invalid output"] == 1


def test_rejects_are_logged_rate_limited(caplog):
    log = RateLimitedLog(logging.getLogger("t"), period_s=60.0)
    with caplog.at_level(logging.WARNING):
        for _ in range(10):
            log.warning("bad CmdVel", "nan")
    assert len(caplog.records) == 1


def test_liveliness_token_and_status(bus):
    watcher = bus.transport()
    seen = []
    watcher.watch_alive(keys.alive_pattern("r1"), lambda k, alive: seen.append((keys.parse_alive(k), alive)))
    statuses = []
    watcher.subscribe(keys.STATUS_ALL, lambda k, p: statuses.append(decode(p, ServiceStatus)))
    svc = make(bus, name="classify", worker="w7")
    assert watcher.alive(keys.ALIVE_ALL) == [keys.alive("r1", "classify", "w7")]
    svc.reject("bad GestureTrace", "x")
    svc.publish_status(force=True)
    assert statuses[-1].rejected == {"bad GestureTrace": 1}
    svc.close()
    assert seen == [(("r1", "classify", "w7"), True), (("r1", "classify", "w7"), False)]
    assert watcher.alive(keys.ALIVE_ALL) == []


def test_clock_follows_sim_clock_key_not_wall_clock(bus):
    from shared.messages import Clock, encode

    svc = make(bus)
    assert svc.now() == 0.0
    bus.transport().publish(keys.clock("r1"), encode(Clock(stamp=42.0)))
    assert svc.now() == 42.0


def test_step_exception_is_survived(bus):
    svc = make(bus)
    calls = []

    def step():
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("boom")
        svc.stop()

    svc.step = step
    svc._wake.set()
    svc.run(idle_timeout_s=0.01)
    assert len(calls) == 2 and svc.rejects["internal error"] == 1


def test_zenoh_settings_precedence():
    import argparse

    s = ZenohSettings.from_env({"WAGGLE_CONNECT": "tcp/127.0.0.1:1", "WAGGLE_MULTICAST": "1"})
    args = argparse.Namespace(mode=None, connect="tcp/127.0.0.1:2,tcp/127.0.0.1:3", listen=None, multicast=False,
                              zenoh_config=None)
    s2 = s.with_args(args)
    assert s2.connect == ["tcp/127.0.0.1:2", "tcp/127.0.0.1:3"] and s2.multicast is False
    assert ZenohSettings().multicast_enabled is True
    assert ZenohSettings(connect=["tcp/127.0.0.1:1"]).multicast_enabled is False
    with pytest.raises(ValueError, match="boolean"):
        ZenohSettings.from_env({"WAGGLE_MULTICAST": "maybe"})
    conf = s2.to_config()
    assert "127.0.0.1:2" in str(conf.get_json("connect/endpoints"))
