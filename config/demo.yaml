# The README demo: tune the bundled KISS-ICP node on simulated VLP-16 drives through a forest
# (its defaults suit the urban scene; among trees a lower initial threshold does better).
# Relative paths: beside this file, else in the working directory (./scripts/demo runs from
# the repository's root; a copy in share/ from wherever you make the bags).
# 16 trials in two processes (two nodes): about 1½ minutes here, 2 with the set-up.
study:
  name: demo_kiss_vlp16
  n_trials: 16
  workers: 2
  sampler: {type: tpe, seed: 0, n_startup_trials: 6}
target:
  node: /kiss_icp_node
  mode: live
  command: [lidartune, kiss-icp-node, --ros-args, -r, pointcloud_topic:=/points,
            -p, registration.max_num_threads:=1]
  input_topic: /points
  odom_topic: /kiss/odometry
parameters:
  # KISS-ICP's own choice is max_range / 100 (1.0 m): half to twice it. Below 0.5 m a VLP-16
  # scan takes 5-10x as long to register outdoors.
  mapping.voxel_size: {type: float, low: 0.5, high: 2.0}
  adaptive_threshold.initial_threshold: {type: float, low: 0.5, high: 4.0, log: true}
  mapping.max_points_per_voxel: {type: int, low: 5, high: 40}
  data.deskew: {type: bool}
fixed: {data.max_range: 100.0}
data:
  train: [demo_out/bags/train_forest]
  test: [demo_out/bags/test_forest]
  cloud_topic: /points
  ground_truth: {topic: /ground_truth}
augmentation: {copies: 1, seed: 0}  # the paper's perturbation, one copy per sequence
objective: {metric: kitti, lengths: [10, 20, 30, 40], aggregate: mean}
replay: {mode: lockstep, scan_timeout_s: 5.0, max_missing_fraction: 0.1}
