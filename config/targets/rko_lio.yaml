# RKO-LIO's own ROS node (PRBonn/rko_lio, rko_lio/ros/online_node.cpp), tuned on your bags.
#
# Read from rko_lio's rko_lio/ros/base_node.cpp and launch/odometry.launch.py: node
# /rko_lio_online_node (package rko_lio, executable online_node), scans on the lidar_topic
# parameter, IMU on imu_topic, odometry on odom_topic (default rko_lio/odom) as the pose of
# base_frame; the LiDAR and IMU frames from /tf (or extrinsic_imu2base_quat_xyzw_xyz and
# extrinsic_lidar2base_quat_xyzw_xyz); parameters read at start-up only and no reset
# service: mode auto picks respawn. base_frame is the LiDAR's here, so the odometry is the
# LiDAR's pose the ground truth is in. Edit data:, the frames and the search space.
#
# Tested with lidartune's bundled rko-lio-node standing in under the same node name, topics
# and parameter names (test/test_target_configs.py): the C++ node cannot be built here.
study:
  name: rko_lio_online_node
  n_trials: 128
  sampler: {type: tpe, seed: 0}
target:
  node: /rko_lio_online_node
  mode: auto
  command: [ros2, run, rko_lio, online_node, --ros-args, -p, lidar_topic:=/points,
            -p, imu_topic:=/imu, -p, base_frame:=lidar, -p, odom_topic:=/rko_lio/odom,
            -p, publish_local_map:=false, -p, publish_deskewed_scan:=false]
  input_topic: /points
  odom_topic: /rko_lio/odom
parameters:
  voxel_size: {type: float, low: 0.2, high: 2.0}
  max_correspondence_distance: {type: float, low: 0.1, high: 2.0, log: true}
  max_expected_jerk: {type: float, low: 0.3, high: 30.0, log: true}
  min_beta: {type: float, low: 10.0, high: 1000.0, log: true}
  double_downsample: {type: bool}
  deskew: {type: bool}
fixed: {max_num_threads: 1}
data:
  train: [bags/train_a]                    # your recordings, with their IMU topic
  test: [bags/test_a]
  cloud_topic: /points
  ground_truth: {topic: /ground_truth}
objective: {metric: kitti, aggregate: mean}
replay: {carry: all}                       # the IMU and /tf go out beside the scans
