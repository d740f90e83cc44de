# The bring-up (simulator, planner, MCAP recorder) on full ROS 2 Jazzy. From the repository root:
#   docker compose -f docker/compose.yaml up --build
#   docker compose -f docker/compose.yaml exec bringup ros2 service call /rcm_planner/plan \
#     rcm_msgs/srv/PlanPath "{planner: rrt_connect, goal: [0.768, 0.406, 0.262, -0.773, -0.644, 1.401, 0.0], execute: true}"
#   docker compose -f docker/compose.yaml exec bringup ros2 bag info out/bags/<timestamp>
# DDS stays inside the container (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST from scripts/env.sh): use
# `exec` into it for ros2 commands. Bags land in ./out/bags on the host.
name: rcm-planner
services:
  bringup:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rcm-planner:jazzy
    command: ["ros2", "launch", "rcm_planner", "bringup.launch.py"]
    environment:
      ROS_DOMAIN_ID: "0"
    volumes:
      - ../out/bags:/rcm/out/bags
    init: true            # forwards SIGTERM from `docker compose stop` to ros2 launch
    stop_grace_period: 20s
    restart: "no"
