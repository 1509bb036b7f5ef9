# The simulated cell as three containers on one ROS domain:
#   docker compose -f docker/compose.yaml up
# then, from any container (or a host on the same domain):
#   docker compose -f docker/compose.yaml exec learner ros2 service call /learner/start_episode \
#     wam_learning_msgs/srv/StartEpisode "{task: via_point, backend: sim}"
x-cell: &cell
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: wam-learning-cell
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
  networks: [cell]

services:
  sim:
    <<: *cell
    command: ["ros2", "run", "wam_sim_bridge", "sim_bridge"]
  learner:
    <<: *cell
    command: ["ros2", "run", "wam_dmp_node", "learner", "--ros-args", "-p", "output_dir:=/data/episodes"]
    volumes: ["./data:/data"]
    depends_on: [sim]
  recorder:
    <<: *cell
    command: ["ros2", "run", "wam_dmp_node", "recorder", "--ros-args", "-p", "output_dir:=/data/recordings"]
    volumes: ["./data:/data"]
    depends_on: [sim]

networks:
  cell: {}
