kiss_icp_node:
  ros__parameters:
    adaptive_threshold.initial_threshold: 2.126291858099893
    data.deskew: true
    data.max_range: 100.0
    mapping.max_points_per_voxel: 5
    mapping.voxel_size: 1.989733115587909
