kiss_icp_node:
  ros__parameters:
    adaptive_threshold.initial_threshold: 2.1191086490519124
    data.deskew: true
    data.max_range: 100.0
    mapping.max_points_per_voxel: 5
    mapping.voxel_size: 1.9970106271903345
