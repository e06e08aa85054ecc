#!/usr/bin/env bash
# Build the waggle image offline, on the locally imported Debian base and the
# wheelhouse that prepare.sh made. Run tools/airgap/prepare.sh first.
#   tools/airgap/build.sh [IMAGE]      (default waggle:latest)
# Environment: WAGGLE_BASE_IMAGE (default waggle-base:bookworm).
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
IMAGE="${1:-${WAGGLE_IMAGE:-waggle:latest}}"
BASE_IMAGE="${WAGGLE_BASE_IMAGE:-waggle-base:bookworm}"
T0=$(date +%s)
log() { printf '[build %4ss] %s\n' "$(( $(date +%s) - T0 ))" "$*"; }
die() { printf 'build: error: %s\n' "$*" >&2; exit 1; }

timeout 10 docker info >/dev/null 2>&1 || die "no docker engine answers; run tools/airgap/prepare.sh first"
docker image inspect "$BASE_IMAGE" >/dev/null 2>&1 || die "base image $BASE_IMAGE is missing; run tools/airgap/prepare.sh first"
ls "$REPO"/wheelhouse/*.whl >/dev/null 2>&1 || die "no wheels in $REPO/wheelhouse; run tools/airgap/prepare.sh first"
python3 "$REPO/tools/airgap/requirements.py" "$REPO/pyproject.toml" | cmp -s - "$REPO/wheelhouse/requirements.txt" \
    || die "the wheelhouse does not match pyproject.toml's dependencies; rerun tools/airgap/prepare.sh"

log "docker build -t $IMAGE --build-arg BASE=$BASE_IMAGE (wheelhouse: $(ls "$REPO"/wheelhouse/*.whl | wc -l) wheels)"
# --network host: the build needs no network (pip runs with --no-index), and
# with --bridge=none the engine has no other network to give a build container.
# The label lets tests/test_compose.py tell an image built from older sources.
src_hash="$(python3 "$REPO/tools/airgap/source_hash.py" "$REPO")"
docker build --network host --build-arg "BASE=$BASE_IMAGE" --label "waggle.source=$src_hash" \
    -t "$IMAGE" -f "$REPO/Dockerfile" "$REPO"
log "built $IMAGE ($(docker image inspect -f '{{.Size}}' "$IMAGE" | awk '{printf "%.0f MB", $1/1e6}'))"
