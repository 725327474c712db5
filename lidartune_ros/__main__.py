"""``python -m lidartune_ros ...``: the ``lidartune`` command, wherever the install put it
(a colcon workspace puts its scripts in ``lib/lidartune_ros``, off ``PATH``)."""

import sys

from lidartune_ros.cli import main

sys.exit(main())
