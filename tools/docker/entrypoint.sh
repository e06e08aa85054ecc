#!/bin/sh
# Entrypoint of the waggle image: `waggle "$@"` with a unique worker id.
#   waggle-entrypoint detect --robot package    -> waggle detect --robot package
#   waggle-entrypoint --exec PROGRAM ARGS...     -> PROGRAM ARGS... (same environment)
#
# With network_mode: host every container has the host's hostname, and each
# container's main process is PID 1, so the services' default worker id
# (hostname-pid) would be the same for every replica under `--scale`.
# Unless WAGGLE_WORKER is set, make one from the hostname and random bytes.
set -eu
if [ -z "${WAGGLE_WORKER:-}" ]; then
    host="$(tr 'A-Z' 'a-z' </proc/sys/kernel/hostname | tr -d '\n' | tr -c 'a-z0-9_-' '-' | cut -c1-40)"
    rand="$(od -An -N4 -tx1 /dev/urandom | tr -d ' \n')"
    WAGGLE_WORKER="${host:-c}-${rand}"
    export WAGGLE_WORKER
fi
if [ "${1:-}" = "--exec" ]; then
    shift
    exec "$@"
fi
exec waggle "$@"
