"""compose.yaml for real: `docker compose up` on the built image.

Needs a Docker engine, the compose v2 plugin and the image (``waggle:latest``,
or ``$WAGGLE_IMAGE``); ``tools/airgap/prepare.sh && tools/airgap/build.sh``
make all three offline. Without an engine the tests are skipped with the
reason; in CI (``CI`` set) a reachable engine without the image is a failure.

The stack test brings up the world's project and both robots' projects from
the real compose.yaml and env files, on free loopback ports, with ``--scale
detect=2``. Each service's program is swapped (by a compose override file)
for a minimal waggle :class:`~shared.service.Service` that only announces
itself, so the test checks the compose wiring itself: containers start,
scaling gives two detect workers, zenoh endpoints from the environment connect
the containers over loopback, each robot's domain sees only its own services,
and a crashed container is restarted. Projects are always taken down.

The demo test runs ``waggle demo`` with every service in a container: the
stacks the demo resolves from compose.yaml are started with ``docker compose
up`` (one project each), the mission and the judge run here, and it checks
report.json like the demo's own test (tests/test_demo.py): success, the goal
within 0.5 m, and the isolation seen by subscribers on ``**`` in each robot's
domain during the demo. It takes as long as the demo (about 2.5 min).
"""

from __future__ import annotations

import json
import os
import runpy
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest

from shared.supervisor import ComposeLauncher, ComposeProject

REPO = Path(__file__).resolve().parent.parent
IMAGE = os.environ.get("WAGGLE_IMAGE", "waggle:latest")
PACKAGE = {"pose", "detect", "localize", "track", "classify", "decode", "plan"}
MESSENGER = {"pose", "detect", "localize", "dance", "plan"}


def _run(cmd: list[str], timeout: float = 120.0, env: dict | None = None, check: bool = True):
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


def _docker_problem() -> str | None:
    """Why docker compose cannot be used here, or None."""
    if shutil.which("docker") is None:
        return "no docker CLI on PATH"
    try:
        info = subprocess.run(["docker", "info", "--format", "{{.ServerVersion}}"], capture_output=True, text=True,
                              timeout=20)
    except subprocess.TimeoutExpired:
        return "docker info timed out (engine not answering)"
    if info.returncode != 0:
        return ("no Docker engine reachable (run tools/airgap/prepare.sh): "
                + (info.stderr.strip().splitlines() or ["?"])[-1])
    if subprocess.run(["docker", "compose", "version"], capture_output=True, timeout=20).returncode != 0:
        return "docker compose v2 plugin missing (run tools/airgap/prepare.sh)"
    inspect = subprocess.run(["docker", "image", "inspect", "-f", '{{index .Config.Labels "waggle.source"}}', IMAGE],
                             capture_output=True, text=True, timeout=20)
    message = None
    if inspect.returncode != 0:
        message = f"image {IMAGE} not built (run tools/airgap/build.sh)"
    elif inspect.stdout.strip() != runpy.run_path(str(REPO / "tools/airgap/source_hash.py"))["source_hash"](REPO):
        message = f"image {IMAGE} was built from other sources than this tree (run tools/airgap/build.sh)"
    if message and os.environ.get("CI"):
        pytest.fail(message + " although a Docker engine is running in CI")
    return message


@pytest.fixture(scope="module")
def docker():
    problem = _docker_problem()
    if problem:
        pytest.skip(problem)


def _free_base_port() -> int:
    """A port P with P and P+1 free on loopback (the sim's robot 0 and 1 endpoints)."""
    for _ in range(50):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            base = probe.getsockname()[1]
        if base > 65000:
            continue
        try:
            with socket.socket() as a, socket.socket() as b:
                a.bind(("127.0.0.1", base))
                b.bind(("127.0.0.1", base + 1))
            return base
        except OSError:
            continue
    raise AssertionError("no two consecutive free loopback ports")


# A minimal service: joins the robot's domain exactly as the real services do
# (settings from the compose environment), announces liveliness and status.
HEARTBEAT = """
import os, sys
from shared.service import Service, ZenohTransport, install_stop_handlers, open_session
from shared.zenoh_config import ZenohSettings
with open_session(ZenohSettings.from_env()) as session:
    service = Service(ZenohTransport(session), robot=os.environ["WAGGLE_ROBOT"], name=sys.argv[1],
                      worker=os.environ.get("WAGGLE_WORKER"))
    install_stop_handlers(service.stop)
    service.run()
"""

# The world: listens on robot i's endpoint tcp/127.0.0.1:<base+i>, one zenoh
# session per domain, like `waggle sim` (whose compose command it receives).
HUB = """
import signal, sys, threading
from shared.service import open_session
from shared.zenoh_config import ZenohSettings
argv = sys.argv[1:]
base = int(argv[argv.index("--base-port") + 1])
stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
sessions = [open_session(ZenohSettings(listen=[f"tcp/127.0.0.1:{base + i}"], multicast=False)) for i in range(2)]
print("hub listening on", base, base + 1, flush=True)
stop.wait()
for s in sessions:
    s.close()
"""


def _override(path: Path) -> Path:
    services = {"sim": HUB, **{name: HEARTBEAT for name in PACKAGE | MESSENGER}}
    lines = ["services:"]
    for name, program in services.items():
        lines.append(f"  {name}:")
        # Through the image's entrypoint, which gives each replica its worker id.
        lines.append(f"    entrypoint: [/usr/local/bin/waggle-entrypoint, --exec, python, -c, {json.dumps(program)}]")
    path.write_text("\n".join(lines) + "\n")
    return path


def _running(project: str, service: str) -> list[str]:
    out = _run(["docker", "ps", "-q", "--filter", f"label=com.docker.compose.project={project}",
                "--filter", f"label=com.docker.compose.service={service}", "--filter", "status=running"]).stdout
    return out.split()


def _status(endpoint: str, wait_s: float = 3.0) -> list[dict]:
    out = _run(["docker", "run", "--rm", "--network", "host", IMAGE, "status", "--connect", endpoint,
                "--no-multicast", "--json", "--wait", str(wait_s)], timeout=60).stdout
    return json.loads(out.strip().splitlines()[-1])


def _wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        if predicate(seen):
            return seen[-1]
        time.sleep(1.0)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}; last seen: {seen[-1:]!r}")


def test_compose_stacks_scale_and_talk_over_loopback(docker, tmp_path):
    base_port = _free_base_port()
    pkg, msg = f"tcp/127.0.0.1:{base_port}", f"tcp/127.0.0.1:{base_port + 1}"
    tag = f"waggletest{os.getpid()}"
    override = _override(tmp_path / "override.yaml")
    base = {"WAGGLE_IMAGE": IMAGE}
    launcher = ComposeLauncher([
        ComposeProject(f"{tag}-sim", "deploy/sim.env", {**base, "WAGGLE_SIM_BASE_PORT": str(base_port)}),
        ComposeProject(f"{tag}-package", "deploy/package.env", {**base, "WAGGLE_CONNECT": pkg}, {"detect": 2}),
        ComposeProject(f"{tag}-messenger", "deploy/messenger.env", {**base, "WAGGLE_CONNECT": msg}),
    ], compose_path=REPO / "compose.yaml", overrides=[override])
    ok = False
    try:
        launcher.start()

        # --scale detect=2: two detect containers run.
        assert len(_running(f"{tag}-package", "detect")) == 2
        assert len(_running(f"{tag}-messenger", "detect")) == 1

        # Each domain sees its robot's services (detect twice, distinct workers), and only those.
        def domain_shows(endpoint, expected, detects):
            def check(seen):
                live = _status(endpoint)
                seen.append(live)
                names = [e["service"] for e in live]
                return set(names) == expected and names.count("detect") == detects
            return check

        live = _wait_for(domain_shows(pkg, PACKAGE, 2), 90, "the package robot's services in its domain")
        assert {e["robot"] for e in live} == {"package"}
        assert len({e["worker"] for e in live if e["service"] == "detect"}) == 2
        live = _wait_for(domain_shows(msg, MESSENGER, 1), 60, "the messenger's services in its domain")
        assert {e["robot"] for e in live} == {"messenger"}

        # restart: unless-stopped: a crashed service container comes back.
        (cid,) = _running(f"{tag}-package", "plan")
        pid = int(_run(["docker", "inspect", "-f", "{{.State.Pid}}", cid]).stdout)
        os.kill(pid, 9)

        def restarted(seen):
            seen.append(int(_run(["docker", "inspect", "-f", "{{.RestartCount}}", cid]).stdout))
            return seen[-1] >= 1 and bool(_running(f"{tag}-package", "plan"))

        _wait_for(restarted, 60, "the killed plan container to restart (RestartCount)")
        ok = True
    finally:
        if not ok:  # shown by pytest on failure
            for project in launcher.projects:
                print(launcher.logs(project, tail=20)[-4000:])
        launcher.stop()
    assert _run(["docker", "ps", "-aq", "--filter", f"label=com.docker.compose.project={tag}-package"]).stdout == ""


def test_demo_through_docker_compose(docker, tmp_path, monkeypatch):
    """`waggle demo` with every service in a container, started by `docker compose up` from compose.yaml.

    The demo resolves its stacks with :func:`shared.supervisor.load_stack`
    and runs them with ``Supervisor``; here ``Supervisor`` is swapped for
    :meth:`ComposeLauncher.from_specs`, which runs exactly those stacks as one
    compose project each. The mission, the human and the judge stay in this
    process, as in the normal demo; the robots' services and the simulator
    run in containers on the host network.
    """
    import shared.supervisor as supervisor
    import sim_bridge.demo as demo

    out = tmp_path / "demo"
    out.mkdir()
    out.chmod(0o755)  # the containers run as an unprivileged user and read the scenario from here
    tag = f"waggledemo{os.getpid()}"
    launchers: list[ComposeLauncher] = []

    def compose_supervisor(specs, log_dir=None, **_ignored):
        launcher = ComposeLauncher.from_specs(specs, prefix=tag, data_dir=out, log_dir=log_dir)
        launchers.append(launcher)
        return launcher

    monkeypatch.setattr(supervisor, "Supervisor", compose_supervisor)
    if hasattr(demo, "Supervisor"):  # in case the demo imports it at module level
        monkeypatch.setattr(demo, "Supervisor", compose_supervisor)
    monkeypatch.setenv("WAGGLE_IMAGE", IMAGE)
    try:
        # Containers start slower than processes and share the CI machine's two cores with
        # dockerd; the demo's wall budget is only a guard (a stopped simulator ends it sooner), and
        # this test is about the stacks running in containers, not their speed.
        code = demo.main(["--out", str(out), "--wall-timeout", "900"])
    finally:
        for launcher in launchers:
            launcher.stop()
    assert launchers, "the demo started no stacks"
    assert _run(["docker", "ps", "-aq", "--filter", f"label=com.docker.compose.project={tag}-package"]).stdout == ""
    # The services really ran in containers: their logs come from `docker compose logs`.
    logs = "\n".join(p.read_text() for p in out.glob(f"logs/**/{tag}-*.log"))
    assert "plan up for robot package" in logs and "dance up for robot messenger" in logs, logs[-3000:]
    report = json.loads((out / "report.json").read_text())
    passed = [p["name"] for p in report["phases"] if p["ok"]]
    assert "startup" in passed, json.dumps(report.get("failure"))  # every service came up in its container
    assert report["success"] and code == 0, (
        f"demo in containers got through {', '.join(passed)}; then: {json.dumps(report.get('failure'))}")
    assert report["goal"]["error_m"] < 0.5 and report["goal"]["reached"]
    for robot, other in (("package", "messenger"), ("messenger", "package")):  # isolation, during the demo
        assert report["isolation"][robot]["owners"].get(robot, 0) > 100
        assert other not in report["isolation"][robot]["owners"]
