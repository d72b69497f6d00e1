"""P-Learning on a recorded run: :func:`learn_from_log` and its result :class:`LogLearning`.

The learner is the one ``drmpc run`` builds for a scenario with the same ``[robot]``,
``[timing]`` and ``[learner]`` tables (:func:`scenarios.loop.build.build_learner`: the paper's
three unicycle predictors, the window ``T0``, change detection on by default in the default
mode). It is fed the log's transitions in order, one :meth:`learning.PLearner.update` per
learner step, as the closed loop feeds it the plant's; at the start of every segment after a
gap its window is emptied (:meth:`learning.PLearner.reset`). After every step its ``alpha``
is recorded; once per ``timing.mpc_period`` of each segment (where a controller would read
it) the ambiguity set is built for the input just applied at the pose just measured, as
the closed loop's learned-set feed does, and its radius and parts recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scenarios.errors import printable
from scenarios.logs.bag import is_bag, read_bag
from scenarios.logs.errors import LogError
from scenarios.logs.robot_file import RobotFile, load_robot_file
from scenarios.logs.tables import read_table
from scenarios.logs.trajectory import (
    RecordedRun,
    Segment,
    check_run,
    default_max_gap,
    resample,
    split_at_gaps,
)
from scenarios.loop.build import build_learner

__all__ = ["LogLearning", "learn_from_log", "learn_from_run", "read_log"]

MAX_LOG_BYTES = 8 << 30
"""Largest log file read, bytes."""
MAX_STEPS = 50_000_000
"""Most learner steps of one log (about 15 min of CPU; 14 hours of data at 1 kHz)."""


@dataclass(frozen=True, eq=False)
class LogLearning:
    """What the learner found in a log, over time (times in seconds from the log's start).

    Attributes
    ----------
    source : str
        The log (and topics) read.
    robot : RobotFile
        The robot file's tables.
    t : numpy.ndarray, shape (K,)
        Time of each learner step: the end of its transition, s.
    alpha : numpy.ndarray, shape (K, p)
        The learner's weights after each step.
    position : numpy.ndarray, shape (K, 2)
        Position ``(x, y)`` at the end of each step, m.
    segment : numpy.ndarray of int, shape (K,)
        Segment of each step (a gap starts a new segment, and empties the window).
    radius_t : numpy.ndarray, shape (R,)
        Times at which the ambiguity set was built, once per MPC period of each segment, s.
    radius, eps, gamma, H : numpy.ndarray, shape (R,)
        Its radius ``eps_hat`` (m), the Lemma's ``eps`` (m), the bound ``gamma`` on
        ``||alpha - alpha*||_inf`` and the model-error factor ``H`` (m).
    window : numpy.ndarray of int, shape (R,)
        Transitions in the window then.
    change_t : numpy.ndarray, shape (C,)
        Times of the learner steps at which a change was detected, s.
    change_window : numpy.ndarray of int, shape (C,)
        Transitions kept in the window after each change.
    segments : list of dict
        Per segment: ``start``, ``end`` (s), ``samples``, ``transitions``, ``resampled``.
    gaps : list of tuple of float
        ``(last time before, first time after)`` of each gap, s.
    max_gap : float
        Gap length used, s.
    n_samples : int
        Samples in the log.
    notes : tuple of str
        How the log was read, converted and resampled (for the report).
    """

    source: str
    robot: RobotFile
    t: np.ndarray
    alpha: np.ndarray
    position: np.ndarray
    segment: np.ndarray
    radius_t: np.ndarray
    radius: np.ndarray
    eps: np.ndarray
    gamma: np.ndarray
    H: np.ndarray
    window: np.ndarray
    change_t: np.ndarray
    change_window: np.ndarray
    segments: list[dict] = field(default_factory=list)
    gaps: list[tuple[float, float]] = field(default_factory=list)
    max_gap: float = math.nan
    n_samples: int = 0
    notes: tuple[str, ...] = ()

    @property
    def p(self) -> int:
        """Number of predictors (length of ``alpha``)."""
        return int(self.alpha.shape[1])


def read_log(path: str | Path, robot: RobotFile, pose_topic: str | None = None,
             cmd_topic: str | None = None) -> RecordedRun:
    """Read and check a log: a ``.csv`` or ``.parquet`` table, or a ROS 2 bag.

    Parameters
    ----------
    path : str or pathlib.Path
    robot : RobotFile
    pose_topic, cmd_topic : str, optional
        Topics of a bag (:mod:`scenarios.logs.bag`); not used for a table.

    Returns
    -------
    RecordedRun
        Checked, its heading unwrapped (:func:`scenarios.logs.trajectory.check_run`).

    Raises
    ------
    LogError
        One line naming the file, topic or column and what is wrong.
    """
    path = Path(path)
    where = printable(str(path))
    if "\x00" in str(path):
        raise LogError(f"LOG {str(path)!r}: a path cannot contain NUL")
    try:
        if not path.exists():
            raise LogError(f"{where}: no such file or folder")
        if path.is_file() and path.stat().st_size > MAX_LOG_BYTES:
            raise LogError(f"{where}: file of {path.stat().st_size} bytes exceeds "
                           f"{MAX_LOG_BYTES} bytes")
        if is_bag(path):
            run = read_bag(path, robot.robot, pose_topic, cmd_topic)
        elif path.suffix.lower() in (".csv", ".parquet"):
            if pose_topic is not None or cmd_topic is not None:
                raise LogError(f"{where}: --pose-topic and --cmd-topic are for bags, not "
                               "tables")
            run = read_table(path, robot.robot)
        else:
            raise LogError(f"{where}: not a log: give a .csv or .parquet table, a bag folder "
                           "or an .mcap file")
    except OSError as err:
        raise LogError(f"{where}: cannot be read: {printable(str(err))}") from None
    return check_run(run, robot.robot)


def learn_from_log(path: str | Path, robot_file: str | Path | RobotFile, *,
                   pose_topic: str | None = None, cmd_topic: str | None = None,
                   max_gap: float | None = None) -> LogLearning:
    """Learn the road from a recorded run (the Python side of ``drmpc learn``).

    Parameters
    ----------
    path : str or pathlib.Path
        The log: a ``.csv`` or ``.parquet`` table (:mod:`scenarios.logs.tables`), a bag
        folder or an ``.mcap`` file (:mod:`scenarios.logs.bag`).
    robot_file : str, pathlib.Path or RobotFile
        The robot file (:mod:`scenarios.logs.robot_file`).
    pose_topic, cmd_topic : str, optional
        Topics of a bag.
    max_gap : float, optional
        An interval between samples longer than this (s) is a gap; default 5 times the
        median interval, at least 2 h.

    Returns
    -------
    LogLearning

    Raises
    ------
    LogError
        For an unusable log, robot file or option (one line: the file, topic or column).
    """
    robot = robot_file if isinstance(robot_file, RobotFile) else load_robot_file(robot_file)
    run = read_log(path, robot, pose_topic, cmd_topic)
    return learn_from_run(run, robot, max_gap=max_gap)


def learn_from_run(run: RecordedRun, robot: RobotFile, *,
                   max_gap: float | None = None) -> LogLearning:
    """Learn from samples already read and checked (see :func:`learn_from_log`)."""
    h = float(robot.timing.h)
    if max_gap is None:
        max_gap = default_max_gap(run.t, h)
    elif not (math.isfinite(max_gap) and max_gap > 0):
        raise LogError(f"--max-gap {max_gap}: give a positive number of seconds")
    bounds = split_at_gaps(run, max_gap)
    steps = sum(float(run.t[b] - run.t[a]) for a, b in bounds) / h
    if steps > MAX_STEPS:
        raise LogError(f"{run.source}: {run.names[0]}: the log spans {steps * h:.4g} s, "
                       f"{steps:.3g} learner steps of h = {h:g} s, more than {MAX_STEPS:.3g} "
                       "(are the times in seconds?)")
    gaps = [(float(run.t[b]), float(run.t[a])) for (_, b), (a, _) in zip(bounds, bounds[1:],
                                                                          strict=False)]
    segments = [resample(run, a, b, h) for a, b in bounds]
    segments = [s for s in segments if s.n_transitions > 0]
    K = sum(s.n_transitions for s in segments)
    if K == 0:
        raise LogError(f"{run.source}: no transition left: every interval between samples is "
                       f"a gap (longer than {max_gap:g} s) or shorter than the step h = {h:g} "
                       "s")
    learner = build_learner(robot)
    every = robot.timing.steps_per_period
    p = learner.p
    alpha = np.empty((K, p))
    times = np.empty(K)
    seg_of = np.empty(K, dtype=int)
    position = np.empty((K, 2))
    rows: list[tuple[float, float, float, float, float, int]] = []
    changes: list[tuple[float, int]] = []
    i = 0
    for s, seg in enumerate(segments):
        if s > 0:
            learner.reset()
        i = _learn_segment(learner, seg, i, every, alpha, rows, changes)
        times[i - seg.n_transitions: i] = seg.t[1:]
        seg_of[i - seg.n_transitions: i] = s
        position[i - seg.n_transitions: i] = seg.X[1:, :2]
    radius = np.array(rows, dtype=float).reshape(-1, 6)
    notes = list(run.notes)
    resampled = sum(s.resampled for s in segments)
    if resampled:
        notes.append(f"{resampled} of {len(segments)} segments were not on the step h = {h:g} "
                     "s and were resampled: pose linearly interpolated (heading unwrapped), "
                     "wheel speeds held.")
    else:
        notes.append(f"The samples were on the step h = {h:g} s: used sample for sample.")
    return LogLearning(
        source=run.source, robot=robot, t=times, alpha=alpha, position=position,
        segment=seg_of,
        radius_t=radius[:, 0], radius=radius[:, 1], eps=radius[:, 2], gamma=radius[:, 3],
        H=radius[:, 4], window=radius[:, 5].astype(int),
        change_t=np.array([c[0] for c in changes], dtype=float),
        change_window=np.array([c[1] for c in changes], dtype=int),
        segments=[_describe(s) for s in segments], gaps=gaps, max_gap=float(max_gap),
        n_samples=run.n_samples, notes=tuple(notes))


def _learn_segment(learner, seg: Segment, i: int, every: int, alpha: np.ndarray,
                   rows: list, changes: list) -> int:
    """Feed one segment's transitions; fill ``alpha`` from row ``i``; return the next row."""
    X, D, t = seg.X.tolist(), seg.D.tolist(), seg.t
    update = learner.update
    n_changes = learner.n_changes
    for k in range(seg.n_transitions):
        update(X[k], D[k], X[k + 1])
        alpha[i] = learner.alpha
        if learner.n_changes != n_changes:
            n_changes = learner.n_changes
            changes.append((float(t[k + 1]), learner.T))
        if (k + 1) % every == 0:
            amb = learner.ambiguity_set(D[k], x=X[k + 1])
            rows.append((float(t[k + 1]), amb.radius, amb.eps, amb.gamma, amb.H, amb.T))
        i += 1
    return i


def _describe(seg: Segment) -> dict:
    return {"start": float(seg.t[0]), "end": float(seg.t[-1]),
            "transitions": seg.n_transitions, "resampled": bool(seg.resampled),
            "first_sample": seg.first_sample}
