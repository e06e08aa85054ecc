"""`waggle up`: reading compose.yaml, restarting with backoff, signals, bad input."""

from __future__ import annotations

import io
import logging
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from shared.cli import COMMANDS
from shared.procs import stop_process
from shared.supervisor import (
    BackoffPolicy,
    ComposeError,
    Supervisor,
    interpolate,
    load_stack,
    main,
    parse_duration_s,
    read_env_file,
    should_restart,
)

REPO = Path(__file__).resolve().parent.parent
COMPOSE = REPO / "compose.yaml"


def write_compose(tmp_path: Path, services: str) -> Path:
    path = tmp_path / "compose.yaml"
    path.write_text("services:\n" + textwrap.indent(textwrap.dedent(services), "  "))
    return path


# ---------------------------------------------------------------- pure parts


def test_backoff_doubles_up_to_the_cap():
    policy = BackoffPolicy(initial_s=0.25, factor=2.0, max_s=1.5)
    assert [policy.delay_s(n) for n in range(1, 6)] == [0.25, 0.5, 1.0, 1.5, 1.5]
    with pytest.raises(ValueError):
        BackoffPolicy(initial_s=0.0)
    with pytest.raises(ValueError):
        policy.delay_s(0)


def test_restart_policies_follow_compose():
    assert should_restart("unless-stopped", 0) and should_restart("always", 1)
    assert should_restart("on-failure", 2) and not should_restart("on-failure", 0)
    assert not should_restart("no", 1)


def test_interpolation_like_compose():
    env = {"SET": "v", "EMPTY": ""}
    assert interpolate("${SET:-d} ${EMPTY:-d} ${EMPTY-d} ${UNSET-d} $SET $$SET", env) == "v d  d v $SET"
    assert interpolate("${UNSET:+x}${SET:+x}${EMPTY+y}", env) == "xy"
    assert interpolate("${UNSET:-${SET}}", env) == "v"
    for bad in ("${", "${1A}", "$ x", "${SET%x}"):
        with pytest.raises(ComposeError):
            interpolate(bad, env)
    with pytest.raises(ComposeError, match="EMPTY: need it"):
        interpolate("${EMPTY:?need it}", env)


def test_durations_and_env_files(tmp_path):
    assert parse_duration_s("2m3s", 1.0) == 123.0
    with pytest.raises(ComposeError):
        parse_duration_s("ten seconds", 1.0)
    good = tmp_path / "good.env"
    good.write_text("# c\nA=1\n\nexport B='two words'\n")
    assert read_env_file(good) == {"A": "1", "B": "two words"}
    bad = tmp_path / "bad.env"
    bad.write_text("A=1\nnot a line\n")
    with pytest.raises(ComposeError, match="bad.env:2"):
        read_env_file(bad)


# ---------------------------------------------------------------- the real compose.yaml


def test_package_stack_from_the_real_compose_file():
    stack = load_stack(COMPOSE, robot="package", environ={})
    names = [s.name for s in stack.services]
    assert names == ["pose", "detect", "localize", "track", "classify", "decode", "plan"]
    for spec in stack.services:
        assert spec.environment["WAGGLE_ROBOT"] == "package"
        assert spec.environment["WAGGLE_CONNECT"] == "tcp/127.0.0.1:7450"
        assert spec.environment["WAGGLE_MULTICAST"] == "0"
        assert spec.restart == "unless-stopped"
        assert spec.argv("py")[:6] == ["py", "-m", "shared.cli", spec.name, "--robot", "package"]
    by_name = {s.name: s for s in stack.services}
    # The start pose comes from deploy/package.env, interpolated into the commands.
    assert by_name["plan"].command == ("plan", "--robot", "package", "--map", "testbed", "--pose", "3.0,3.0,0.0")
    assert by_name["pose"].command == ("pose", "--robot", "package", "--pose", "3.0,3.0,0.0")
    assert by_name["localize"].command == ("localize", "--robot", "package", "--map", "testbed", "--pose",
                                           "3.0,3.0,0.0")
    # Optional settings are passed through only when set, never as "".
    assert not {"WAGGLE_CONFIG", "ZENOH_CONFIG", "WAGGLE_LISTEN"} & set(by_name["detect"].environment)


def test_messenger_stack_has_its_own_domain_and_services():
    stack = load_stack(COMPOSE, robot="messenger", environ={})
    names = {s.name for s in stack.services}
    assert "dance" in names and "classify" not in names and "decode" not in names
    assert {s.environment["WAGGLE_CONNECT"] for s in stack.services} == {"tcp/127.0.0.1:7451"}


def test_shell_environment_overrides_the_env_file_and_scale_applies():
    stack = load_stack(COMPOSE, robot="package", names=["detect"], scale={"detect": 3},
                       environ={"WAGGLE_CONNECT": "tcp/127.0.0.1:9999", "ZENOH_CONFIG": "/etc/z.json5"})
    (detect,) = stack.services
    assert detect.environment["WAGGLE_CONNECT"] == "tcp/127.0.0.1:9999"
    assert detect.environment["ZENOH_CONFIG"] == "/etc/z.json5"
    assert detect.replicas == 3


def test_every_compose_command_is_a_waggle_command():
    stacks = [load_stack(COMPOSE, robot=r, environ={}) for r in ("package", "messenger")]
    stacks.append(load_stack(COMPOSE, profile="sim", environ={}))
    commands = {spec.command[0] for stack in stacks for spec in stack.services}
    assert commands <= set(COMMANDS), commands - set(COMMANDS)
    assert "sim" in commands


def test_unknown_service_is_a_clear_error_with_exit_2(capsys):
    assert main(["nosuch", "--robot", "package", "--compose", str(COMPOSE)]) == 2
    err = capsys.readouterr().err
    assert "nosuch" in err and "available: pose, detect" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, needle", [
    (["--robot", "Bad Robot"], "robot id"),
    (["--compose", "/nonexistent/compose.yaml", "--robot", "package"], "cannot read compose file"),
    ([], "--robot"),
    (["--robot", "package", "--scale", "detect"], "SERVICE=N"),
    (["--robot", "package", "--scale", "dance=2"], "--scale dance"),
])
def test_bad_command_lines_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    assert needle in capsys.readouterr().err


# ---------------------------------------------------------------- running processes

CRASH = """\
crash:
  entrypoint: [python3, -c,
               "import sys, time; open(sys.argv[1], 'a').write(repr(time.monotonic()) + '\\\\n'); sys.exit(3)",
               "{marks}"]
  restart: unless-stopped
  profiles: [t]
"""


def test_crashing_service_is_restarted_with_exponential_backoff(tmp_path, caplog):
    marks = tmp_path / "starts.txt"
    compose = write_compose(tmp_path, CRASH.format(marks=marks))
    stack = load_stack(compose, profile="t", environ={})
    policy = BackoffPolicy(initial_s=0.1, factor=2.0, max_s=0.4, reset_after_s=30.0)
    sup = Supervisor(stack.services, backoff=policy, log_dir=tmp_path / "logs")
    caplog.set_level(logging.INFO, logger="waggle.up")
    deadline = time.monotonic() + 20.0
    sup.start()
    try:
        while len(sup.events) < 5 and time.monotonic() < deadline:
            sup.step()
            time.sleep(0.02)
    finally:
        sup.stop(grace_s=2.0)
    assert len(sup.events) >= 5, "the crashing service was not restarted five times in 20 s"
    assert [e.delay_s for e in sup.events[:5]] == [0.1, 0.2, 0.4, 0.4, 0.4]
    assert [e.attempt for e in sup.events[:5]] == [1, 2, 3, 4, 5]
    assert all(e.returncode == 3 for e in sup.events)
    starts = [float(x) for x in marks.read_text().split()]
    assert len(starts) >= 5
    # Each restart came no sooner than its backoff after the previous start.
    for gap, event in zip((b - a for a, b in zip(starts, starts[1:], strict=False)), sup.events, strict=False):
        assert gap >= event.delay_s
    assert "restarting crash-1 (restart #1)" in caplog.text
    assert "exited with code 3" in caplog.text


def test_healthy_run_resets_the_backoff(tmp_path):
    marks = tmp_path / "starts.txt"
    compose = write_compose(tmp_path, CRASH.format(marks=marks))
    stack = load_stack(compose, profile="t", environ={})
    # reset_after_s=0: every run counts as healthy, so the delay never grows.
    sup = Supervisor(stack.services, backoff=BackoffPolicy(0.05, 2.0, 1.0, reset_after_s=0.0), log_dir=tmp_path)
    deadline = time.monotonic() + 15.0
    sup.start()
    try:
        while len(sup.events) < 3 and time.monotonic() < deadline:
            sup.step()
            time.sleep(0.02)
    finally:
        sup.stop(grace_s=2.0)
    assert [e.delay_s for e in sup.events[:3]] == [0.05, 0.05, 0.05]


def test_on_failure_and_no_policies_and_scale(tmp_path):
    compose = write_compose(tmp_path, f"""\
    ok:
      entrypoint: [python3, -c, "import os, sys; open(sys.argv[1] + os.environ['WAGGLE_WORKER'], 'w').close()",
                   "{tmp_path}/ok-"]
      environment:
        WAGGLE_WORKER:
      restart: on-failure
      profiles: [t]
    fail:
      entrypoint: [python3, -c, "raise SystemExit(4)"]
      restart: "no"
      profiles: [t]
    """)
    stack = load_stack(compose, profile="t", environ={"WAGGLE_WORKER": "w"}, scale={"ok": 2})
    sup = Supervisor(stack.services, backoff=BackoffPolicy(0.05), log_dir=tmp_path / "logs")
    t0 = time.monotonic()
    code = sup.run(poll_s=0.02)
    assert time.monotonic() - t0 < 15.0
    assert code == 1  # `fail` exited 4 and was (rightly) not restarted
    assert sup.events == []
    # two replicas, each ran once, each with its own worker id
    assert sorted(p.name for p in tmp_path.glob("ok-*")) == ["ok-w-1", "ok-w-2"]
    assert {w.name: w.returncode for w in sup.workers} == {"ok-1": 0, "ok-2": 0, "fail-1": 4}


def test_sigterm_is_forwarded_and_shutdown_is_clean(tmp_path):
    ready, stopped = tmp_path / "ready", tmp_path / "stopped"
    child = (
        "import signal, sys, time\n"
        "def stop(signum, frame):\n"
        f"    open({str(stopped)!r}, 'w').write(signal.Signals(signum).name)\n"
        "    sys.exit(0)\n"
        "signal.signal(signal.SIGTERM, stop)\n"
        f"open({str(ready)!r}, 'w').close()\n"
        "time.sleep(60)\n"
    )
    compose = write_compose(tmp_path, f"""\
    sleeper:
      entrypoint: ["python3", "-c", {_yaml_str(child)}]
      restart: unless-stopped
      stop_grace_period: 5s
      profiles: [t]
    """)
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "up", "--profile", "t", "--compose", str(compose)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline = time.monotonic() + 15.0
        while not ready.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert ready.exists(), "the supervised service never started"
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=15.0)
    finally:
        if proc.poll() is None:
            stop_process(proc, grace_s=5.0)
            proc.communicate()
    assert proc.returncode == 0, out.decode(errors="replace")
    assert stopped.read_text() == "SIGTERM"
    assert b"restarting" not in out  # a requested stop is not a crash


def _yaml_str(text: str) -> str:
    """A YAML double-quoted scalar for ``text``."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


# ---------------------------------------------------------------- configuration errors are fatal, crashes are not

# A long-running sibling: it must be stopped along with the failed service, not left to run its course.
SLEEPER = """\
sleeper:
  entrypoint: [python3, -c, "import time; time.sleep(600)"]
  restart: always
  profiles: [t]
"""


def _assert_gone(pid: int) -> None:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return
    os.kill(pid, signal.SIGKILL)
    pytest.fail(f"pid {pid} outlived its supervisor")


def _run_in_thread(sup: Supervisor, timeout_s: float) -> int:
    """``sup.run()``, failing the test (after stopping everything) if it has not returned within ``timeout_s``."""
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(sup.run(poll_s=0.02)), daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        sup.request_stop(signal.SIGKILL)
        thread.join(10.0)
        pytest.fail(f"Supervisor.run() was still supervising {timeout_s:.0f} s after a service exited 2; "
                    f"restarts: {[(e.worker, e.returncode) for e in sup.events]}")
    return result[0]


def test_a_service_exiting_2_is_not_restarted_and_run_stops_everything_and_returns_2(tmp_path):
    """Exit 2 is fatal whatever the restart policy; the line is stderr's last, not the last line of output."""
    child = ("import sys; print('stdout, block-buffered to the file: written last'); "
             "print('bad --pose', file=sys.stderr); sys.exit(2)")
    compose = write_compose(tmp_path, textwrap.dedent(f"""\
    late:
      entrypoint: [python3, -c, {_yaml_str(child)}]
      restart: always
      profiles: [t]
    """) + SLEEPER)
    sup = Supervisor(load_stack(compose, profile="t", environ={}).services, backoff=BackoffPolicy(0.05),
                     log_dir=tmp_path / "logs")
    code = _run_in_thread(sup, timeout_s=60.0)  # generous for a loaded machine: without the feature it never ends
    assert code == 2
    assert sup.failure == "late: bad --pose"
    assert sup.events == []  # nothing was restarted
    assert [w.restarts for w in sup.workers] == [0, 0]
    assert {w.name: w.returncode for w in sup.workers} == {"late-1": 2, "sleeper-1": -signal.SIGTERM}
    # The log file still gets both streams.
    text = (tmp_path / "logs" / "late-1.log").read_text()
    assert "bad --pose" in text and "stdout, block-buffered" in text


def test_check_reports_the_failure_to_a_runner_that_drives_the_supervisor_itself(tmp_path, caplog):
    """`check()` = one step + `failure`; it leaves stopping to its caller, and the first failure is the one kept."""
    compose = write_compose(tmp_path, textwrap.dedent("""\
    bad:
      entrypoint: [python3, -c, "import sys; print('first', file=sys.stderr); sys.exit(2)"]
      restart: unless-stopped
      profiles: [t]
    silent:
      entrypoint: [python3, -c, "import sys; sys.exit(2)"]
      restart: on-failure
      profiles: [t]
    """) + SLEEPER)
    sup = Supervisor(load_stack(compose, profile="t", environ={}).services, backoff=BackoffPolicy(0.05),
                     stream=io.BytesIO())
    sup.start()
    try:
        bad, silent, sleeper = sup.workers
        bad.proc.wait(timeout=30.0)
        assert sup.check() == "bad: first"  # step() reaps in order: bad's is the first failure even if both ended
        if silent.proc is not None:
            silent.proc.wait(timeout=30.0)
        assert sup.check() == "bad: first"  # the second one does not replace the first
        assert bad.done and bad.proc is None and bad.restart_at is None
        assert silent.done and silent.returncode == 2 and silent.restart_at is None
        assert sleeper.proc is not None and sleeper.proc.poll() is None  # check() stops nothing itself
        pid = sleeper.proc.pid
    finally:
        sup.stop(grace_s=5.0)
    assert sleeper.returncode == -signal.SIGTERM
    _assert_gone(pid)
    assert sup.events == []
    assert "silent-1 exited with code 2" in caplog.text and "printed nothing on stderr" in caplog.text


def test_a_usage_error_stops_waggle_up_with_exit_2_and_its_error_line(tmp_path):
    """End to end: `waggle up` prints one line naming the service and argparse's error, and exits 2 within 5 s.

    The 5 s bound is the feature (a configuration error must not keep a robot's stack restarting); it covers
    starting waggle up and the service and both Python start-ups, several times over on an idle machine."""
    compose = write_compose(tmp_path, textwrap.dedent("""\
    plan:
      command: [plan, --robot, pkg, --pose]
      restart: always
      profiles: [t]
    """) + SLEEPER)
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "up", "--profile", "t", "--compose", str(compose),
                             "--backoff-initial", "0.05", "--log-level", "INFO"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    t0 = time.monotonic()
    try:
        out, err = proc.communicate(timeout=60.0)  # generous: without the feature it would run for ever
    except subprocess.TimeoutExpired:
        stop_process(proc, grace_s=5.0)
        out, err = proc.communicate()
        pytest.fail("waggle up was still running 60 s after a service's usage error:\n" + err[-3000:])
    elapsed_s = time.monotonic() - t0
    assert proc.returncode == 2, err[-3000:]
    assert elapsed_s < 5.0, f"waggle up took {elapsed_s:.1f} s to stop on a usage error"
    assert err.splitlines()[-1] == "waggle up: plan: waggle plan: error: argument --pose: expected one argument"
    assert "restarting plan" not in err
    assert "plan-1 | usage: waggle plan" in out  # the service's stderr still comes through on stdout, prefixed
    _assert_gone(int(re.search(r"started sleeper-1 \(pid (\d+)\)", err).group(1)))


def test_a_crash_with_exit_1_is_still_restarted(tmp_path):
    child = "import sys; print('Traceback: something broke', file=sys.stderr); sys.exit(1)"
    compose = write_compose(tmp_path, f"""\
    crasher:
      entrypoint: [python3, -c, {_yaml_str(child)}]
      restart: always
      profiles: [t]
    """)
    sup = Supervisor(load_stack(compose, profile="t", environ={}).services,
                     backoff=BackoffPolicy(0.05, 2.0, 0.2, reset_after_s=30.0), log_dir=tmp_path / "logs")
    sup.start()
    try:
        worker = sup.workers[0]
        for _ in range(3):
            worker.proc.wait(timeout=30.0)
            assert sup.check() is None
            assert worker.restart_at is not None and not worker.done
            sup.step(now=worker.restart_at)  # its restart is due: started again
            assert worker.proc is not None
    finally:
        sup.stop(grace_s=5.0)
    assert [(e.returncode, e.attempt) for e in sup.events] == [(1, 1), (1, 2), (1, 3)]
    assert worker.restarts == 3
    assert sup.failure is None
    assert (tmp_path / "logs" / "crasher-1.log").read_text().count("something broke") >= 3


# ---------------------------------------------------------------- the compose launcher (fake docker CLI)


def test_compose_launcher_runs_projects_in_order_and_always_takes_them_down(tmp_path):
    calls = tmp_path / "calls.txt"
    fake = tmp_path / "docker"
    # Records argv and WAGGLE_TEST_MARK (set only by the pkg project); `up` of the project named "broken" fails.
    fake.write_text(f"#!/bin/sh\necho \"$WAGGLE_TEST_MARK $*\" >> {calls}\n"
                    "case \"$*\" in *'-p broken'*' up '*) echo nope >&2; exit 1;; esac\n")
    fake.chmod(0o755)
    from shared.supervisor import ComposeLauncher, ComposeProject

    launcher = ComposeLauncher([
        ComposeProject("world", "deploy/sim.env", services=("sim",)),
        ComposeProject("pkg", "deploy/package.env", {"WAGGLE_TEST_MARK": "m"}, {"detect": 2}),
        ComposeProject("broken", "deploy/messenger.env"),
    ], compose_path=COMPOSE, overrides=[tmp_path / "o.yaml"], docker=str(fake))
    with pytest.raises(RuntimeError, match="nope"):
        launcher.start()
    launcher.stop()
    lines = calls.read_text().splitlines()
    files = f"-f {COMPOSE} -f {tmp_path / 'o.yaml'}"
    assert lines == [
        f" compose -p world --env-file {REPO / 'deploy/sim.env'} {files} up -d sim",
        f"m compose -p pkg --env-file {REPO / 'deploy/package.env'} {files} up -d --scale detect=2",
        f" compose -p broken --env-file {REPO / 'deploy/messenger.env'} {files} up -d",
        f" compose -p broken --env-file {REPO / 'deploy/messenger.env'} {files} down -t 5 --remove-orphans",
        f"m compose -p pkg --env-file {REPO / 'deploy/package.env'} {files} down -t 5 --remove-orphans",
        f" compose -p world --env-file {REPO / 'deploy/sim.env'} {files} down -t 5 --remove-orphans",
    ]


def test_a_program_that_cannot_start_is_retried_with_backoff_not_fatal(tmp_path, caplog):
    compose = write_compose(tmp_path, """\
    ghost:
      entrypoint: [/nonexistent/waggle-program]
      restart: always
      profiles: [t]
    """)
    sup = Supervisor(load_stack(compose, profile="t", environ={}).services,
                     backoff=BackoffPolicy(0.05, 2.0, 0.2, reset_after_s=30.0), log_dir=tmp_path)
    caplog.set_level(logging.ERROR, logger="waggle.up")
    deadline = time.monotonic() + 10.0
    sup.start()
    try:
        while len(sup.events) < 4 and time.monotonic() < deadline:
            sup.step()
            time.sleep(0.02)
    finally:
        sup.stop(grace_s=1.0)
    assert [(e.returncode, e.delay_s) for e in sup.events[:4]] == [(127, 0.05), (127, 0.1), (127, 0.2), (127, 0.2)]
    assert "cannot start ghost-1" in caplog.text


def test_compose_launcher_from_specs_runs_the_same_stacks(tmp_path):
    """What waggle up would run as processes becomes one compose project per stack."""
    from shared.supervisor import ComposeLauncher

    env = {"WAGGLE_SIM_BASE_PORT": "20000", "WAGGLE_SCENARIO": str(tmp_path / "run.yaml")}
    specs = load_stack(COMPOSE, profile="sim", environ=env).services
    specs += load_stack(COMPOSE, robot="package", names=["detect", "track"], scale={"detect": 2},
                        environ={**env, "WAGGLE_CONNECT": "tcp/127.0.0.1:20000"}).services
    launcher = ComposeLauncher.from_specs(specs, prefix="t", data_dir=tmp_path)
    sim, pkg = launcher.projects
    assert (sim.name, sim.services, sim.scale) == ("t-sim", ("sim",), {})
    assert (pkg.name, pkg.services, pkg.scale) == ("t-package", ("detect", "track"), {"detect": 2})
    assert pkg.env_file == str(REPO / "deploy" / "package.env")
    assert pkg.environ["WAGGLE_CONNECT"] == "tcp/127.0.0.1:20000" and pkg.environ["WAGGLE_ROBOT"] == "package"
    assert sim.environ["WAGGLE_DATA_DIR"] == str(tmp_path.resolve()) and sim.environ["COMPOSE_PROFILES"] == "sim"
    assert launcher.compose_path == COMPOSE
    cmd = launcher.command(pkg, "up", "-d")
    assert cmd[:6] == ["docker", "compose", "-p", "t-package", "--env-file", str(REPO / "deploy" / "package.env")]


def test_cpu_seconds_names_each_running_worker_and_finished_stays_a_property():
    from shared.supervisor.compose_file import ServiceSpec

    spec = ServiceSpec(name="busy", entrypoint=("python", "-c"),
                       command=("import time\nt = time.process_time()\n"
                                "while time.process_time() - t < 0.3: pass\ntime.sleep(30)",))
    sup = Supervisor([spec], stream=io.BytesIO())
    sup.start()
    try:
        assert sup.finished is False  # a property: a bound method would always be truthy
        deadline = time.monotonic() + 20.0
        used = {}
        while time.monotonic() < deadline and used.get("busy-1", 0.0) < 0.3:
            used = sup.cpu_seconds()
            time.sleep(0.1)
        assert set(used) == {"busy-1"} and 0.3 <= used["busy-1"] < 5.0
    finally:
        sup.stop(grace_s=2.0)
    assert sup.finished is True and sup.cpu_seconds() == {}
