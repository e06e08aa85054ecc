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
# (which services the robot runs), WAGGLE_ROBOT, WAGGLE_CONNECT (its domain) and
# where it starts on the map (WAGGLE_POSE, WAGGLE_MAP) for the testbed scenario.
# To run a robot's stack on its own machine, point WAGGLE_CONNECT at the
# machine that listens for that robot's domain, e.g.
#   WAGGLE_CONNECT=tcp/<world-host>:7450 docker compose --env-file deploy/package.env up -d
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
  # Files the services read (scenario, map, robot config, zenoh config), read-only.
  # Set WAGGLE_DATA_DIR to an absolute host folder to see it at the same path in
  # every container (so WAGGLE_SCENARIO=/abs/dir/run.yaml works in both worlds);
  # by default ./deploy is mounted at /data.
  volumes:
    - ${WAGGLE_DATA_DIR:-./deploy}:${WAGGLE_DATA_DIR:-/data}:ro

x-waggle-env: &waggle-env
  WAGGLE_ROBOT: ${WAGGLE_ROBOT:-}
  WAGGLE_CONNECT: ${WAGGLE_CONNECT:-tcp/127.0.0.1:7450}
  WAGGLE_MODE: ${WAGGLE_MODE:-peer}
  WAGGLE_MULTICAST: ${WAGGLE_MULTICAST:-0}
  WAGGLE_LOG_LEVEL: ${WAGGLE_LOG_LEVEL:-INFO}
  # Optional: passed through only when set (in the shell or the env file).
  WAGGLE_LISTEN:
  ZENOH_CONFIG:
  WAGGLE_CONFIG:
  WAGGLE_WORKER:

services:
  # ---------------------------------------------------------------- the world
  sim:
    <<: *waggle
    profiles: [sim]
    # Robot i of the scenario listens on tcp/127.0.0.1:<base+i> (testbed: package
    # 7450, messenger 7451), ground truth on <base+100>; compose runs in real time.
    command: [sim, "${WAGGLE_SCENARIO:-testbed}", --base-port, "${WAGGLE_SIM_BASE_PORT:-7450}",
              --rate, "${WAGGLE_SIM_RATE:-1}"]
    environment:
      WAGGLE_LOG_LEVEL: ${WAGGLE_LOG_LEVEL:-INFO}

  # ---------------------------------------------------------------- a robot's stack
  pose:
    <<: *waggle
    profiles: [package, messenger]
    command: [pose, --robot, "${WAGGLE_ROBOT:-}", --pose, "${WAGGLE_POSE:-0,0,0}"]
    environment: *waggle-env

  detect:
    <<: *waggle
    profiles: [package, messenger]
    command: [detect, --robot, "${WAGGLE_ROBOT:-}"]
    environment: *waggle-env

  localize:
    <<: *waggle
    profiles: [package, messenger]
    command: [localize, --robot, "${WAGGLE_ROBOT:-}", --map, "${WAGGLE_MAP:-testbed}", --pose, "${WAGGLE_POSE:-0,0,0}"]
    environment: *waggle-env

  track:
    <<: *waggle
    profiles: [package]  # it needs a depth camera: the messenger has none
    command: [track, --robot, "${WAGGLE_ROBOT:-}", --pose, "${WAGGLE_POSE:-0,0,0}"]
    environment: *waggle-env

  classify:
    <<: *waggle
    profiles: [package]
    command: [classify, --robot, "${WAGGLE_ROBOT:-}"]
    environment: *waggle-env

  decode:
    <<: *waggle
    profiles: [package]
    command: [decode, --robot, "${WAGGLE_ROBOT:-}"]
    environment: *waggle-env

  dance:
    <<: *waggle
    profiles: [messenger]
    command: [dance, --robot, "${WAGGLE_ROBOT:-}", --map, "${WAGGLE_MAP:-testbed}"]
    environment: *waggle-env

  plan:
    <<: *waggle
    profiles: [package, messenger]
    command: [plan, --robot, "${WAGGLE_ROBOT:-}", --map, "${WAGGLE_MAP:-testbed}", --pose, "${WAGGLE_POSE:-0,0,0}"]
    environment: *waggle-env

  # ---------------------------------------------------------------- a ROS 2 robot (opt-in)
  # A ROS 2 robot running rmw_zenoh (Jazzy or later) as this robot's camera, odometry and base, instead of the
  # simulator: docker compose --env-file deploy/ros2.env up (README, "On a real robot").
  ros2:
    <<: *waggle
    profiles: [ros2]
    command: [ros2, --robot, "${WAGGLE_ROBOT:-}", --router, "${WAGGLE_ROS2_ROUTER:-tcp/127.0.0.1:7447}",
              --ros-domain, "${ROS_DOMAIN_ID:-0}"]
    environment:
      <<: *waggle-env
      WAGGLE_ROS2_TOPICS:
      WAGGLE_CAMERA_HEIGHT:
      WAGGLE_CAMERA_TILT_DEG:
      WAGGLE_CAMERA_X:

  # ---------------------------------------------------------------- recording (opt-in)
  # One robot's domain into a rosbag2 MCAP file that Foxglove opens (README, "Recording and replay"):
  #   docker compose --env-file deploy/package.env --profile record up record
  record:
    <<: *waggle
    profiles: [record]
    restart: "no"  # a finished recording is not started again over its own file
    command: [record, --robot, "${WAGGLE_ROBOT:-}", --out, "${WAGGLE_RECORD_OUT:-/recordings/record.mcap}",
              --compress, "${WAGGLE_RECORD_COMPRESS:-jpeg}", --image-hz, "${WAGGLE_RECORD_IMAGE_HZ:-2}",
              --depth-hz, "${WAGGLE_RECORD_DEPTH_HZ:-0.5}"]
    volumes:
      - ${WAGGLE_RECORD_DIR:-./recordings}:/recordings
    environment: *waggle-env
