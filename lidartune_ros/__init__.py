"""Black-box hyper-parameter tuning of ROS 2 LiDAR odometry nodes."""

__version__ = '0.1.0'
