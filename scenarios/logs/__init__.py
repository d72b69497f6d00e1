"""Learning from a robot's own recorded run: ``drmpc learn LOG --robot FILE.toml --out DIR``.

* :mod:`scenarios.logs.robot_file`: the robot file (the scenario schema's ``[robot]``,
  ``[timing]``, ``[learner]`` tables);
* :mod:`scenarios.logs.tables`: CSV and Parquet logs, read in batches;
* :mod:`scenarios.logs.bag`: ROS 2 bags (sqlite3 or MCAP) through rosbags;
* :mod:`scenarios.logs.trajectory`: the checks of a recorded run, its gaps and its
  resampling to the learner's step;
* :mod:`scenarios.logs.learn`: the learner fed the log (:func:`learn_from_log`);
* :mod:`scenarios.logs.outputs`: the tables, figures and report it writes;
* :mod:`scenarios.logs.command`: the body of the command.

The rules (columns, topics, times, gaps, resampling) are stated in ``docs/logs.md``.
"""

from scenarios.logs.errors import LogError
from scenarios.logs.learn import LogLearning, learn_from_log, learn_from_run, read_log
from scenarios.logs.robot_file import RobotFile, load_robot_file

__all__ = ["LogError", "LogLearning", "RobotFile", "learn_from_log", "learn_from_run",
           "load_robot_file", "read_log"]
