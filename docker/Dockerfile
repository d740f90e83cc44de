# syntax=docker/dockerfile:1
# rcm-planner on a full ROS 2 Jazzy (Ubuntu 24.04, Python 3.12): `ros2 launch`, `ros2 bag` (MCAP).
#   docker compose -f docker/compose.yaml up --build        # from the repository root
# The build runs the same scripts CI runs (`make setup`, with ROS_DISTRO=jazzy sourced: a venv with
# --system-site-packages + requirements/python.txt, colcon build of ros2_ws). See docker/README.md.
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PYTHON=python3 \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    PIP_NO_CACHE_DIR=1

# What scripts/setup.sh would otherwise apt-get itself (cmake, compilers, Python headers, venv, colcon,
# headless EGL for MuJoCo), plus the ROS packages the bring-up and `ros2 bag play` need. Not pinned:
# the base image's ROS packages move with it; the Python stack is pinned in requirements/.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      build-essential cmake make git \
      python3-dev python3-venv python3-colcon-common-extensions \
      libegl1 libegl-mesa0 libgl1-mesa-dri \
      ros-jazzy-launch-ros ros-jazzy-rosbag2-storage-mcap ros-jazzy-ros2bag \
      ros-jazzy-sensor-msgs ros-jazzy-trajectory-msgs ros-jazzy-visualization-msgs ros-jazzy-std-srvs \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /rcm
# What make setup reads (it creates the venv and colcon-builds ros2_ws in one step, so a change of
# the sources re-runs it; pip's downloads are not cached in the image).
COPY Makefile ./
COPY requirements/ requirements/
COPY scripts/ scripts/
COPY ros2_ws/src/ ros2_ws/src/
COPY tests/ tests/

# make setup with the system ROS sourced (ROS_DISTRO=jazzy -> system mode in scripts/setup.sh).
# numpy: requirements/python.txt pins numpy 2.x and the venv's copy shadows Ubuntu's numpy 1.26,
# which the apt ROS packages' rosidl C extensions were compiled against (see docker/README.md);
# the Pinocchio/coal wheels (cmeel-boost) require numpy >= 2, so it cannot simply be dropped.
# The smoke test below fails the build if the message C extensions cannot work with the venv's numpy.
COPY docker/smoke_test.py docker/
RUN . /opt/ros/jazzy/setup.bash \
 && make setup \
 && . scripts/env.sh \
 && python docker/smoke_test.py

# The bring-up's shell: system ROS, then the project's venv and overlay.
RUN printf '%s\n' 'source /opt/ros/jazzy/setup.bash' 'source /rcm/scripts/env.sh' >> /root/.bashrc
COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "rcm_planner", "bringup.launch.py"]
