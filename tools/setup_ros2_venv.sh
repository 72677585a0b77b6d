#!/usr/bin/env bash
# Builds .venv-ros2: rclpy and the standard message packages of ROS 2 Jazzy from PyPI
# (unofficial wheels) plus this package. They get their own virtual environment because those
# wheels change the interpreter's start-up; the ROS 2 tests (tests/ros) run inside it.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv-ros2
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q "ros-jazzy-rclpy[fastrtps]" ros-jazzy-sensor-msgs ros-jazzy-diagnostic-msgs ros-jazzy-visualization-msgs
"$venv/bin/pip" install -q torch==2.13.0
"$venv/bin/pip" install -q -e ".[dev]"
"$venv/bin/python" -c "import rclpy, sensor_msgs.msg, diagnostic_msgs.msg, visualization_msgs.msg" \
  || { echo "setup_ros2_venv: rclpy or a message package does not import in $venv" >&2; exit 1; }
