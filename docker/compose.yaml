# The simulated cell as containers on one ROS domain:
#   docker compose -f docker/compose.yaml up --scale worker=4
# starts the sim bridge, the learner, the recorder and 4 rollout workers (any number; 0 is fine).
# Each worker names itself from its container's hostname and process id
# (/rollout_workers/w_<host>_<pid>, wam_sim_bridge.core.naming), so replicas never collide; the
# learner discovers every ExecuteRollouts server (sim_discovery) and splits each sim batch among
# them and the bridge, in proportion to their measured throughput (docs/scaling.md). Workers
# on other machines of the same ROS domain join the same way.
# Then, from any container (or a host on the same domain):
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
    command: ["ros2", "run", "wam_dmp_node", "learner", "--ros-args", "-p", "output_dir:=/data/episodes",
              "-p", "sim_discovery:=true"]
    volumes: ["./data:/data"]
    depends_on: [sim]
  recorder:
    <<: *cell
    command: ["ros2", "run", "wam_dmp_node", "recorder", "--ros-args", "-p", "output_dir:=/data/recordings"]
    volumes: ["./data:/data"]
    depends_on: [sim]
  worker:
    <<: *cell
    command: ["ros2", "run", "wam_sim_bridge", "rollout_worker"]

networks:
  cell: {}
