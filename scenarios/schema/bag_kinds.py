"""Which robot kinds' runs can be written as ROS 2 bags (``drmpc run --bag``, ``drmpc export``).

Data of the robot kinds, apart from :mod:`scenarios.bags` so that ``drmpc run --bag`` refuses
another kind before the run without importing rosbags (about 1.9 s of CPU with its message
types); the bag writer checks the same before it writes.
"""

from __future__ import annotations

from scenarios.errors import CampaignError

__all__ = ["BAG_ROBOT_KINDS", "check_bag_support"]

BAG_ROBOT_KINDS = ("unicycle",)
"""Robot kinds whose runs are written as bags (the topics' wheel speeds and odometry speeds
are those of the differential drive)."""


def check_bag_support(kind: str, what: str) -> None:
    """Refuse a robot kind whose runs are not written as bags (CampaignError naming ``what``)."""
    if kind not in BAG_ROBOT_KINDS:
        raise CampaignError(f"{what}: the bag's topics are those of a differential drive "
                            f"(robot.kind = {', '.join(map(repr, BAG_ROBOT_KINDS))}); this "
                            f"run's robot is {kind!r}")
