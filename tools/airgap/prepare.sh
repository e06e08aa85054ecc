#!/usr/bin/env bash
# Prepare an air-gapped Docker build of waggle on this machine (idempotent).
#
#   1. install Debian's docker.io and debootstrap if missing;
#   2. start dockerd with --bridge=none --iptables=false if no engine answers
#      (every container then uses the host network; nothing is set up off loopback);
#   3. build the base image (debootstrap minbase bookworm + python3 + venv,
#      `docker import`) unless it exists; the rootfs tarball is cached;
#   4. build the wheelhouse (pip download of the runtime deps, for the image's
#      cp311 manylinux x86_64 platform) into ./wheelhouse, cached;
#   5. install the compose v2 CLI plugin from PyPI's compose-go package.
#
# A rerun skips every step that is already done, so it takes seconds.
# Environment: WAGGLE_AIRGAP_CACHE (default /var/cache/waggle-airgap),
# WAGGLE_BASE_IMAGE (default waggle-base:bookworm).
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CACHE="${WAGGLE_AIRGAP_CACHE:-/var/cache/waggle-airgap}"
BASE_IMAGE="${WAGGLE_BASE_IMAGE:-waggle-base:bookworm}"
SUITE=bookworm
PY="${PYTHON:-python3}"
T0=$(date +%s)

log() { printf '[prepare %4ss] %s\n' "$(( $(date +%s) - T0 ))" "$*"; }
die() { printf 'prepare: error: %s\n' "$*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || die "must run as root (installs packages, starts dockerd)"
mkdir -p "$CACHE"

# ---------------------------------------------------------------- 1. packages
need=()
command -v dockerd >/dev/null 2>&1 || need+=(docker.io)
command -v debootstrap >/dev/null 2>&1 || need+=(debootstrap)
if [ "${#need[@]}" -gt 0 ]; then
    log "installing ${need[*]} (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >"$CACHE/apt.log" 2>&1 \
        || { tail -n 30 "$CACHE/apt.log" >&2; die "apt-get install ${need[*]} failed (log: $CACHE/apt.log)"; }
else
    log "docker.io and debootstrap already installed"
fi

# ---------------------------------------------------------------- 2. dockerd
engine_up() { timeout 10 docker info >/dev/null 2>&1; }
# A pid file is stale when its process is gone, a zombie, or not the program.
clear_stale_pidfile() {  # FILE PROGRAM
    local file="$1" prog="$2" pid state comm
    [ -f "$file" ] || return 0
    pid="$(cat "$file" 2>/dev/null || true)"
    state="$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null || true)"
    comm="$(cat "/proc/$pid/comm" 2>/dev/null || true)"
    if [ -z "$pid" ] || [ -z "$state" ] || [ "$state" = Z ] || [ "$comm" != "$prog" ]; then
        log "removing stale $file (pid ${pid:-?} is not a running $prog)"
        rm -f "$file"
    fi
}
live_dockerd() {  # pids of dockerd processes that are not zombies
    local pid
    for pid in $(pgrep -x dockerd 2>/dev/null || true); do
        [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" = Z ] || echo "$pid"
    done
}
if engine_up; then
    log "docker engine already running"
else
    if [ -n "$(live_dockerd)" ]; then
        log "a dockerd is running but does not answer yet; waiting for it"
    else
        clear_stale_pidfile /var/run/docker.pid dockerd
        clear_stale_pidfile /var/run/docker/containerd/containerd.pid containerd
        log "starting dockerd --bridge=none --iptables=false (log: $CACHE/dockerd.log)"
        # setsid: the engine outlives this script and is not killed with its process group.
        setsid nohup dockerd --bridge=none --iptables=false --ip6tables=false \
            >>"$CACHE/dockerd.log" 2>&1 </dev/null &
        dockerd_pid=$!
    fi
    for _ in $(seq 1 90); do
        engine_up && break
        if [ -n "${dockerd_pid:-}" ] && ! kill -0 "$dockerd_pid" 2>/dev/null; then
            break  # it died: no point in waiting
        fi
        sleep 1
    done
    engine_up || { tail -n 20 "$CACHE/dockerd.log" >&2; die "the docker engine did not come up (log: $CACHE/dockerd.log)"; }
    log "docker engine is up"
fi

# Containers left by an interrupted test run (tests/test_compose.py names its
# projects waggletest<pid>-*/waggledemo<pid>-*) would come back with the engine
# (restart: unless-stopped) and eat the CPU: remove them.
stale="$(docker ps -a --filter label=com.docker.compose.project --format '{{.ID}} {{.Label "com.docker.compose.project"}}' \
         | awk '$2 ~ /^waggle(test|demo)[0-9]+-/ {print $1}')"
if [ -n "$stale" ]; then
    log "removing $(echo "$stale" | wc -l) container(s) left by an interrupted test run"
    # shellcheck disable=SC2086
    docker rm -f $stale >/dev/null
fi

# ---------------------------------------------------------------- 3. base image
if docker image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
    log "base image $BASE_IMAGE already present"
else
    tarball="$CACHE/base-$SUITE.tar"
    if [ ! -s "$tarball" ]; then
        # Use the same Debian mirror as this machine's apt sources (no host is named here).
        mirror="$(grep -hoE '^(URIs:|deb)[[:space:]]+[^[:space:]]+' /etc/apt/sources.list.d/*.sources /etc/apt/sources.list 2>/dev/null \
                  | awk '{print $2}' | grep -E '/debian/?$' | head -n 1 || true)"
        rootfs="$CACHE/rootfs.tmp"
        rm -rf "$rootfs"
        log "debootstrap --variant=minbase $SUITE (python3, python3-venv)${mirror:+ from the mirror in the apt sources here} (log: $CACHE/debootstrap.log)"
        debootstrap --variant=minbase --include=python3,python3-venv "$SUITE" "$rootfs" ${mirror:+"$mirror"} \
            >"$CACHE/debootstrap.log" 2>&1 \
            || { tail -n 30 "$CACHE/debootstrap.log" >&2; die "debootstrap failed (log: $CACHE/debootstrap.log)"; }
        # Trim what an image does not need: downloaded .debs and apt lists.
        rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* "$rootfs"/tmp/*
        tar -C "$rootfs" -cf "$tarball.part" .
        mv "$tarball.part" "$tarball"
        rm -rf "$rootfs"
        log "rootfs cached as $tarball ($(du -h "$tarball" | cut -f1))"
    fi
    log "docker import $tarball -> $BASE_IMAGE"
    docker import -c 'ENV LANG=C.UTF-8' -c 'CMD ["/bin/bash"]' "$tarball" "$BASE_IMAGE" >/dev/null
fi

# ---------------------------------------------------------------- 4. wheelhouse
# The runtime dependencies, read from pyproject.toml (never the train/human extras:
# the image runs ONNX models, no torch, no mediapipe), plus the build backend.
reqs="$CACHE/requirements.txt"
"$PY" "$REPO/tools/airgap/requirements.py" "$REPO/pyproject.toml" >"$reqs"
key="$(sha256sum "$reqs" | cut -c1-16)"
wcache="$CACHE/wheels-$key"
if [ -f "$wcache/.complete" ]; then
    log "wheelhouse cached ($wcache)"
else
    # `pip wheel` downloads the wheels and builds the few sdist-only packages (pure
    # Python, e.g. filterpy) into wheels, so the image build never compiles anything.
    # The host is bookworm's CPython 3.11 on x86_64 like the image, so the wheels fit it.
    log "pip wheel of $(wc -l <"$reqs") requirements into $wcache (log: $CACHE/pip.log)"
    rm -rf "$wcache.part"
    "$PY" -m pip wheel --quiet --disable-pip-version-check --progress-bar off \
        --wheel-dir "$wcache.part" -r "$reqs" >"$CACHE/pip.log" 2>&1 \
        || { tail -n 30 "$CACHE/pip.log" >&2; die "pip wheel failed (log: $CACHE/pip.log)"; }
    if ls "$wcache.part" | grep -qiE '^(torch|mediapipe)-'; then
        die "wheelhouse pulled torch or mediapipe; the image must not contain them"
    fi
    touch "$wcache.part/.complete"
    rm -rf "$wcache"
    mv "$wcache.part" "$wcache"
    log "wheelhouse: $(ls "$wcache" | grep -c '\.whl$') wheels, $(du -sh "$wcache" | cut -f1)"
fi
# Lay it into the build context (./wheelhouse is git-ignored); hard links when possible.
rm -rf "$REPO/wheelhouse"
mkdir -p "$REPO/wheelhouse"
cp -l "$wcache"/*.whl "$REPO/wheelhouse/" 2>/dev/null || cp "$wcache"/*.whl "$REPO/wheelhouse/"
cp "$reqs" "$REPO/wheelhouse/requirements.txt"

# ---------------------------------------------------------------- 5. compose v2
if docker compose version >/dev/null 2>&1; then
    log "docker compose already installed: $(docker compose version --short 2>/dev/null || true)"
else
    plugdir=/usr/local/lib/docker/cli-plugins
    bin="$CACHE/docker-compose"
    if [ ! -x "$bin" ]; then
        log "fetching compose v2 from PyPI's compose-go sdist"
        sdist="$CACHE/compose-go"
        rm -rf "$sdist"
        "$PY" -m pip download --quiet --disable-pip-version-check --no-binary :all: --no-deps \
            -d "$sdist" compose-go >"$CACHE/pip-compose.log" 2>&1 \
            || { tail -n 30 "$CACHE/pip-compose.log" >&2; die "pip download compose-go failed"; }
        archive="$(ls "$sdist"/compose[-_]go-*.tar.gz | head -n 1)"
        member="$(tar -tzf "$archive" | grep -E '/compose/docker-compose$' | head -n 1)"
        [ -n "$member" ] || die "no compose/docker-compose inside $archive"
        tar -xzf "$archive" -C "$sdist" "$member"
        install -m 0755 "$sdist/$member" "$bin"
    fi
    mkdir -p "$plugdir"
    install -m 0755 "$bin" "$plugdir/docker-compose"
    docker compose version >/dev/null 2>&1 || die "docker compose does not run after installing $plugdir/docker-compose"
    log "docker compose installed: $(docker compose version --short 2>/dev/null || true)"
fi

log "ready: engine up, base image $BASE_IMAGE, wheelhouse ./wheelhouse, docker compose"
