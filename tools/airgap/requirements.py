"""Print the image's requirements, one per line, from pyproject.toml.

The runtime dependencies only (never the train/human extras: the image runs
ONNX models, no torch, no mediapipe), plus the build backend so that the
project itself installs offline. Used by prepare.sh (wheelhouse) and build.sh
(to check that the wheelhouse is current).

    python3 tools/airgap/requirements.py [pyproject.toml]
"""

import sys
import tomllib

path = sys.argv[1] if len(sys.argv) > 1 else "pyproject.toml"
with open(path, "rb") as f:
    project = tomllib.load(f)
for requirement in project["project"]["dependencies"] + project["build-system"]["requires"]:
    print(requirement)
