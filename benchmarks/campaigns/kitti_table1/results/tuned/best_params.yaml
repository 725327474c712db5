kiss_icp_node:
  ros__parameters:
    adaptive_threshold.initial_threshold: 1.2378997867411285
    data.deskew: true
    data.max_range: 100.0
    mapping.max_points_per_voxel: 5
    mapping.voxel_size: 1.9973384687350901
