"""The one place that builds a zenoh session config from flags and the environment.

Precedence, lowest first: zenoh defaults, the ``ZENOH_CONFIG`` file (json5),
environment variables, command-line flags. Peer mode is the default, so no
router is needed; multicast scouting can be switched off for deployments
and tests that must stay on loopback.

Environment variables
---------------------
``WAGGLE_ROBOT``      robot id (used by services, not by zenoh itself)
``ZENOH_CONFIG``      path to a zenoh json5 config file
``WAGGLE_MODE``       peer | client | router (default peer)
``WAGGLE_CONNECT``    comma-separated endpoints to connect to, e.g. ``tcp/127.0.0.1:7451``
``WAGGLE_LISTEN``     comma-separated endpoints to listen on
``WAGGLE_MULTICAST``  1/0: multicast scouting on or off (default: on unless endpoints are given)

Examples
--------
>>> settings = ZenohSettings.from_env({"WAGGLE_CONNECT": "tcp/127.0.0.1:7451", "WAGGLE_MULTICAST": "0"})
>>> settings.connect, settings.multicast
(['tcp/127.0.0.1:7451'], False)
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

MODES = ("peer", "client", "router")


def _split(value: str | None) -> list[str]:
    return [part.strip() for part in (value or "").split(",") if part.strip()]


def _flag(value: str | None) -> bool | None:
    if value is None or value == "":
        return None
    lowered = value.strip().lower()
    if lowered in ("1", "true", "yes", "on"):
        return True
    if lowered in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"expected a boolean (1/0, true/false), got {value!r}")


@dataclass
class ZenohSettings:
    """What waggle needs to say about a zenoh session."""

    mode: str = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    multicast: bool | None = None  # None: on unless explicit endpoints are given
    config_file: str | None = None

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> ZenohSettings:
        env = os.environ if env is None else env
        return cls(
            mode=env.get("WAGGLE_MODE", "peer") or "peer",
            connect=_split(env.get("WAGGLE_CONNECT")),
            listen=_split(env.get("WAGGLE_LISTEN")),
            multicast=_flag(env.get("WAGGLE_MULTICAST")),
            config_file=env.get("ZENOH_CONFIG") or None,
        )

    def with_args(self, args: argparse.Namespace) -> ZenohSettings:
        """Override with whatever flags were given on the command line."""
        out = ZenohSettings(self.mode, list(self.connect), list(self.listen), self.multicast, self.config_file)
        if getattr(args, "mode", None):
            out.mode = args.mode
        if getattr(args, "connect", None):
            out.connect = _split(args.connect)
        if getattr(args, "listen", None):
            out.listen = _split(args.listen)
        if getattr(args, "multicast", None) is not None:
            out.multicast = args.multicast
        if getattr(args, "zenoh_config", None):
            out.config_file = args.zenoh_config
        return out

    @property
    def multicast_enabled(self) -> bool:
        if self.multicast is not None:
            return self.multicast
        return not (self.connect or self.listen)

    def to_config(self):
        """Build a ``zenoh.Config``."""
        import zenoh

        if self.mode not in MODES:
            raise ValueError(f"zenoh mode must be one of {MODES}, not {self.mode!r}")
        conf = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        if self.connect:
            conf.insert_json5("connect/endpoints", json.dumps(self.connect))
        if self.listen:
            conf.insert_json5("listen/endpoints", json.dumps(self.listen))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_enabled))
        return conf


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """The zenoh flags every waggle process takes (env vars give their defaults)."""
    group = parser.add_argument_group("zenoh")
    group.add_argument("--mode", choices=MODES, help="zenoh mode (env WAGGLE_MODE, default peer)")
    group.add_argument("--connect", metavar="ENDPOINTS",
                       help="comma-separated endpoints to connect to (env WAGGLE_CONNECT)")
    group.add_argument("--listen", metavar="ENDPOINTS",
                       help="comma-separated endpoints to listen on (env WAGGLE_LISTEN)")
    group.add_argument("--zenoh-config", metavar="FILE", help="zenoh json5 config file (env ZENOH_CONFIG)")
    group.add_argument("--multicast", dest="multicast", action="store_true", default=None,
                       help="enable multicast scouting")
    group.add_argument("--no-multicast", dest="multicast", action="store_false",
                       help="disable multicast scouting (env WAGGLE_MULTICAST=0)")


def settings_from_args(args: argparse.Namespace, env: Mapping[str, str] | None = None) -> ZenohSettings:
    return ZenohSettings.from_env(env).with_args(args)
