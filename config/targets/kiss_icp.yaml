# The upstream C++ kiss_icp_node (PRBonn/kiss-icp, ros/), tuned on your bags.
#
# Read from kiss-icp's ros/src/OdometryServer.cpp and ros/launch/odometry.launch.py: node
# /kiss_icp_node (package kiss_icp), scans on pointcloud_topic (SensorDataQoS; odometry.launch.py
# remaps it with topic:=), odometry on /kiss/odometry, its parameters read at start-up only and
# no reset service: mode auto picks respawn, a fresh node per run started with the trial's
# values (--ros-args --params-file, appended to the command). Edit data: and the search space.
#
# Tested with lidartune's bundled kiss-icp-node standing in under the same node name, topics
# and parameter names (test/test_target_configs.py): the C++ node cannot be built here.
study:
  name: kiss_icp_node
  n_trials: 128
  sampler: {type: tpe, seed: 0}
target:
  node: /kiss_icp_node
  mode: auto
  command: [ros2, run, kiss_icp, kiss_icp_node, --ros-args, -r, pointcloud_topic:=/points,
            -p, publish_debug_clouds:=false, -p, publish_odom_tf:=false]
  input_topic: /points
  odom_topic: /kiss/odometry
parameters:
  mapping.voxel_size: {type: float, low: 0.2, high: 2.0}         # its default: max_range / 100
  mapping.max_points_per_voxel: {type: int, low: 5, high: 40}
  adaptive_threshold.initial_threshold: {type: float, low: 0.5, high: 4.0, log: true}
  adaptive_threshold.min_motion_th: {type: float, low: 0.01, high: 0.5, log: true}
  data.deskew: {type: bool}
fixed: {data.max_range: 100.0}
data:
  train: [bags/train_a, bags/train_b]      # your recordings (rosbag2 or ROS 1)
  test: [bags/test_a]
  cloud_topic: /points                     # as recorded; the tuner replays it on /points
  ground_truth: {topic: /ground_truth}     # or {file: poses.txt, format: tum} or {tf: {...}}
objective: {metric: kitti, aggregate: mean}
