"""Shared pytest fixtures.

``team_shared``: the team folder beside the repo (``../shared``), or the
``WAGGLE_TEAM_SHARED`` env var; tests that need it skip with a reason when absent.
``free_port``: a TCP port on 127.0.0.1 nobody listens on right now.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def team_shared_dir() -> Path | None:
    env = os.environ.get("WAGGLE_TEAM_SHARED")
    for candidate in ([Path(env)] if env else []) + [REPO.parent / "shared", Path("/work/shared")]:
        if (candidate / "maps" / "depot.yaml").is_file():
            return candidate
    return None


@pytest.fixture
def team_shared() -> Path:
    path = team_shared_dir()
    if path is None:
        pytest.skip("team folder with maps/depot.yaml not found beside the repo (set WAGGLE_TEAM_SHARED)")
    return path


@pytest.fixture
def depot_yaml(team_shared: Path) -> Path:
    return team_shared / "maps" / "depot.yaml"


def pick_free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def free_port() -> int:
    return pick_free_port()
