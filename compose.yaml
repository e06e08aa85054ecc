# waggle on docker compose: one image, one compose service per component,
# one stack (compose project) per robot. The service definitions here are the
# single source of truth: `waggle up --robot ID` runs the same commands and
# environment as supervised local processes, reading this file.
#
# Every robot has its own zenoh domain: a loopback endpoint that the simulator
# bridge (standing for the physical world) listens on, and that the robot's
# services connect to. Nothing else joins two domains.
#
#   docker compose --env-file deploy/sim.env up -d                  # the world: sim bridge
#   docker compose --env-file deploy/package.env up -d              # package robot's stack
#   docker compose --env-file deploy/messenger.env up -d            # messenger's stack
#   docker compose --env-file deploy/package.env up -d --scale detect=2
#   docker compose --env-file deploy/package.env down
#
# Each env file sets COMPOSE_PROJECT_NAME (one project per robot), COMPOSE_PROFILES
# (which services the robot runs), WAGGLE_ROBOT and WAGGLE_CONNECT (its domain).
# To run a robot's stack on its own machine, point WAGGLE_CONNECT at the
# machine that listens for that robot's domain, e.g.
#   WAGGLE_CONNECT=tcp/192.0.2.10:7451 docker compose --env-file deploy/package.env up -d
# (the shell environment overrides the env file).
#
# All containers use the host network (the air-gapped engine runs with
# --bridge=none): no ports are published, endpoints are loopback by default.
# Scalable services have no container_name and no fixed listen port: replicas
# connect to the robot's domain endpoint and listen on an ephemeral loopback port.

x-waggle: &waggle
  image: ${WAGGLE_IMAGE:-waggle:latest}
  network_mode: host
  restart: unless-stopped
  stop_grace_period: 10s
  init: false

x-waggle-env: &waggle-env
  WAGGLE_ROBOT: ${WAGGLE_ROBOT:-}
  WAGGLE_CONNECT: ${WAGGLE_CONNECT:-tcp/127.0.0.1:7451}
  WAGGLE_LISTEN: ${WAGGLE_LISTEN:-}
  WAGGLE_MODE: ${WAGGLE_MODE:-peer}
  WAGGLE_MULTICAST: ${WAGGLE_MULTICAST:-0}
  ZENOH_CONFIG: ${ZENOH_CONFIG:-}
  WAGGLE_CONFIG: ${WAGGLE_CONFIG:-}
  WAGGLE_LOG_LEVEL: ${WAGGLE_LOG_LEVEL:-INFO}

services:
  # ---------------------------------------------------------------- the world
  sim:
    <<: *waggle
    profiles: [sim]
    command: [sim, "${WAGGLE_SCENARIO:-testbed}"]
    environment:
      WAGGLE_MULTICAST: ${WAGGLE_MULTICAST:-0}
      WAGGLE_LOG_LEVEL: ${WAGGLE_LOG_LEVEL:-INFO}
      # robot=endpoint pairs: the bridge listens on each robot's domain endpoint.
      WAGGLE_DOMAINS: ${WAGGLE_DOMAINS:-package=tcp/127.0.0.1:7451,messenger=tcp/127.0.0.1:7452}
      WAGGLE_REALTIME: ${WAGGLE_REALTIME:-1}

  # ---------------------------------------------------------------- a robot's stack
  pose:
    <<: *waggle
    profiles: [package, messenger]
    command: [pose]
    environment: *waggle-env

  detect:
    <<: *waggle
    profiles: [package, messenger]
    command: [detect]
    environment: *waggle-env

  track:
    <<: *waggle
    profiles: [package, messenger]
    command: [track]
    environment: *waggle-env

  classify:
    <<: *waggle
    profiles: [package]
    command: [classify]
    environment: *waggle-env

  decode:
    <<: *waggle
    profiles: [package]
    command: [decode]
    environment: *waggle-env

  dance:
    <<: *waggle
    profiles: [messenger]
    command: [dance]
    environment: *waggle-env

  plan:
    <<: *waggle
    profiles: [package, messenger]
    command: [plan]
    environment: *waggle-env
