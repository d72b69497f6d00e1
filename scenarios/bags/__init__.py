"""Runs out as ROS 2 bags: ``drmpc run --bag`` and ``drmpc export RUN_DIR``.

* :mod:`scenarios.bags.writer`: the bag of a run (MCAP storage, rosbags' writer) and its
  topics;
* :mod:`scenarios.bags.command`: the body of ``drmpc export``.
"""

from scenarios.bags.writer import BAG_TOPICS, check_bag_support, write_run_bag

__all__ = ["BAG_TOPICS", "check_bag_support", "write_run_bag"]
