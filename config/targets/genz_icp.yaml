# GenZ-ICP's own ROS 2 node (cocel-postech/genz-icp, ros/), tuned on your bags.
#
# Read from genz-icp's ros/ros2/OdometryServer.cpp and ros/launch/odometry.launch.py: node
# /odometry_node (package genz_icp, executable odometry_node), scans on pointcloud_topic
# (reliable, a queue of 1: keep replay.window at 1; odometry.launch.py remaps it with
# topic:=), odometry on /genz/odometry, its parameters flat (voxel_size, not
# mapping.voxel_size), read at start-up only and no reset service: mode auto picks respawn, a
# fresh node per run started with the trial's values (--ros-args --params-file, appended to
# the command). Its launch file's config_file is a flat YAML the node reads itself, not a
# params file: start it with ros2 run, as here. Edit data: and the search space (its ranges
# from the node's configs and its parameter tuning guide, ros/config/).
#
# Tested with lidartune's bundled genz-icp-node standing in under the same node name, topics
# and parameter names (-p upstream_names:=true; test/test_target_configs.py): the C++ node
# cannot be built here.
study:
  name: genz_icp_odometry_node
  n_trials: 128
  sampler: {type: tpe, seed: 0}
target:
  node: /odometry_node
  mode: auto
  command: [ros2, run, genz_icp, odometry_node, --ros-args, -r, pointcloud_topic:=/points,
            -p, visualize:=false, -p, publish_odom_tf:=false]
  input_topic: /points
  odom_topic: /genz/odometry
parameters:
  voxel_size: {type: float, low: 0.1, high: 1.5, log: true}          # 0.3 default, 0.3-1.0 in its configs
  planarity_threshold: {type: float, low: 0.05, high: 0.5, log: true}  # 0.1-0.3 in its configs
  desired_num_voxelized_points: {type: int, low: 500, high: 8000, log: true}
  initial_threshold: {type: float, low: 0.5, high: 8.0, log: true}
  max_points_per_voxel: {type: int, low: 1, high: 20}
  deskew: {type: bool}
fixed: {max_range: 100.0}
data:
  train: [bags/train_a, bags/train_b]      # your recordings (rosbag2 or ROS 1)
  test: [bags/test_a]
  cloud_topic: /points                     # as recorded; the tuner replays it on /points
  ground_truth: {topic: /ground_truth}     # or {file: poses.txt, format: tum} or {tf: {...}}
objective: {metric: kitti, aggregate: mean}
