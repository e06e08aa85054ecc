"""Print a hash of the sources that go into the waggle image.

build.sh stamps the image with it (label ``waggle.source``) and
tests/test_compose.py compares, so a test never runs silently on an image
built from older sources.

    python3 tools/airgap/source_hash.py [REPO]
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

PACKAGES = ("shared", "services", "sim_bridge")
SUFFIXES = {".py", ".yaml", ".yml", ".json", ".toml", ".onnx", ".pgm", ".sh"}
FILES = ("pyproject.toml", "Dockerfile", "compose.yaml", "tools/docker/entrypoint.sh")


def source_hash(repo: str | Path) -> str:
    """SHA-256 over the relative paths and contents of the image's source files."""
    repo = Path(repo)
    paths = [repo / f for f in FILES if (repo / f).is_file()]
    for package in PACKAGES:
        paths += [p for p in (repo / package).rglob("*")
                  if p.is_file() and p.suffix in SUFFIXES and "__pycache__" not in p.parts]
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.relative_to(repo).as_posix().encode() + b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


if __name__ == "__main__":
    print(source_hash(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent.parent))
