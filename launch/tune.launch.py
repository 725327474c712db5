"""A study, the tuner as the ROS node ``/lidartune_tuner``:

    ros2 launch lidartune_ros tune.launch.py config:=FILE [n_trials:=N] [out:=DIR]
        [storage:=URL] [study:=NAME] [workers:=N] [network:=auto|loopback|inherit]
        [log_level:=info]

Ctrl-C stops it as it stops ``lidartune tune``: the running trial FAILs "interrupted", the
outputs of the trials so far are written, every process the tuner started ends with it.
"""

from lidartune_ros.ros.launching import tune_launch


def generate_launch_description():
    return tune_launch()
