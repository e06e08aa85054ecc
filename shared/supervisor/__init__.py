"""``waggle up``: run a robot's services as supervised local processes.

The service definitions live in one place, ``compose.yaml``: the command and
environment of each service, which robot profile runs it, its restart policy
and replica count. ``waggle up`` reads that file (with the same ``${VAR}``
interpolation and env-file rules as ``docker compose``) and runs the selected
services as local subprocesses instead of containers, so there is no second
list of services to drift out of step.

::

    waggle up --robot package                    # the package robot's whole stack
    waggle up detect track --robot package       # a subset
    waggle up --robot package --scale detect=2   # two detect workers
    waggle up --profile sim                      # the simulator bridge

What it does:

* selects the services whose ``profiles`` contain the robot's profile (the
  ``COMPOSE_PROFILES`` of its env file ``deploy/<robot>.env``, else the robot
  id), or the ones named on the command line;
* starts each as ``python -m shared.cli <command>`` (the image's entrypoint is
  ``waggle``) with the service's environment, its output prefixed by
  ``<service>-<n> |`` like compose, or written to ``--log-dir``;
* restarts a process that exits, as its compose ``restart`` policy says
  (``unless-stopped``/``always``: any exit; ``on-failure``: non-zero; ``no``:
  never), after an exponential backoff that resets once a process has run
  for a while, and logs every restart;
* does not restart a service that exits 2, a usage or configuration error
  (see :mod:`shared.supervisor.process`): it stops every service and exits
  2, printing one line with the service's name and its last error line;
* forwards SIGINT/SIGTERM to all children, waits for them (the compose
  ``stop_grace_period``, default 10 s) and kills whatever is left.

The same machinery is a library (:func:`load_stack`, :class:`Supervisor`)
for ``waggle demo`` and for tests; :class:`ComposeLauncher` runs the same
stacks as ``docker compose`` projects behind the same start/step/stop interface.

The package, along those seams: :mod:`~shared.supervisor.compose_file`
(reading compose.yaml, env files, interpolation, :func:`load_stack`),
:mod:`~shared.supervisor.process` (backoff, restart policies, the process
:class:`Supervisor`), :mod:`~shared.supervisor.launcher` (the docker compose
projects) and :mod:`~shared.supervisor.cli` (``waggle up``'s command line).
Every name is importable from ``shared.supervisor`` itself.

Examples
--------
>>> interpolate("tcp/${HOST:-127.0.0.1}:${PORT}", {"PORT": "7451"})
'tcp/127.0.0.1:7451'
>>> BackoffPolicy(initial_s=0.5, factor=2.0, max_s=3.0).delay_s(4)
3.0
"""

from shared.supervisor.cli import build_parser, main
from shared.supervisor.compose_file import (
    RESTART_POLICIES,
    ComposeError,
    ServiceSpec,
    Stack,
    StackSource,
    default_compose_path,
    interpolate,
    load_compose,
    load_stack,
    parse_duration_s,
    read_env_file,
    select_services,
    service_spec,
)
from shared.supervisor.launcher import ComposeLauncher, ComposeProject
from shared.supervisor.process import CONFIG_ERROR_EXIT, BackoffPolicy, RestartEvent, Supervisor, should_restart

__all__ = [
    "CONFIG_ERROR_EXIT", "RESTART_POLICIES", "BackoffPolicy", "ComposeError", "ComposeLauncher", "ComposeProject",
    "RestartEvent", "ServiceSpec", "Stack", "StackSource", "Supervisor", "build_parser", "default_compose_path",
    "interpolate", "load_compose", "load_stack", "main", "parse_duration_s", "read_env_file", "select_services",
    "service_spec", "should_restart",
]
