# The same workspace on a standard ROS 2 Jazzy install (the distribution's rclpy instead of
# the PyPI wheels). Build from the repository root:
#   docker build -f docker/Dockerfile -t wam-learning-cell .
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-pip python3-numpy python3-scipy python3-matplotlib python3-yaml python3-pytest \
      ros-jazzy-rosidl-default-generators \
    && rm -rf /var/lib/apt/lists/*

COPY docker/requirements.txt /tmp/requirements.txt
RUN pip3 install --no-cache-dir --break-system-packages -r /tmp/requirements.txt

WORKDIR /ws
COPY src src
RUN source /opt/ros/jazzy/setup.bash && colcon build --event-handlers console_cohesion+

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "run", "wam_dmp_node", "learner"]
