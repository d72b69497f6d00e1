"""A recorded run as samples, its checks, and its resampling to the learner's step.

What every reader returns (:class:`RecordedRun`): sample times ``t`` (s), poses ``(x, y,
theta)`` (m, m, rad) and the wheel speeds ``(v_left, v_right)`` (rad/s) held from each sample
to the next, so that samples ``i`` and ``i + 1`` make one transition.

The rules (also in ``docs/logs.md``):

* **Checks** (:func:`check_run`): at least two samples; every value finite (the first bad
  row is named); times strictly increasing (an unsorted or a repeated timestamp is named,
  with its rows); units that can be told apart from the data: a heading in degrees (it turns
  about 57 times faster than the wheel speeds make it turn, or faster than any wheel speed
  of the robot can), wheel speeds in deg/s or rpm, times in ms or ns (the robot moves that
  many times slower or faster than its wheel speeds say).
* **Heading**: unwrapped (:func:`numpy.unwrap`: a step of more than pi between samples is
  taken as a wrap of 2 pi), so that a quaternion's yaw in (-pi, pi] gives the continuous
  heading the model integrates. A heading without wraps is left bit for bit as it is.
* **Gaps** (:func:`split_at_gaps`): an interval between samples longer than ``max_gap``
  (default: 5 times the median interval, and at least 2 h) cuts the run into segments;
  the transition across a gap is not used, and the learner's window is emptied at the
  start of every segment after the first.
* **Resampling** (:func:`resample`): a segment whose intervals all equal ``h`` (within
  1e-6 h) is used sample for sample, as it is. Otherwise it is resampled to the grid
  ``t_a + k h`` from its first sample ``t_a`` up to its last: the pose linearly interpolated
  in time (``x``, ``y`` and the unwrapped heading), the wheel speeds held (zero-order hold:
  at a grid time, the speeds of the last sample at or before it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scenarios.logs.errors import LogError

__all__ = ["GRID_TOLERANCE", "RecordedRun", "Segment", "check_run", "default_max_gap",
           "resample", "split_at_gaps"]

GRID_TOLERANCE = 1e-6
"""Relative tolerance, in units of ``h``, of "the log is already on the learner's grid"."""

GAP_FACTOR = 5.0
"""Default gap: an interval longer than this many times the median interval (and 2 h)."""

UNIT_FACTORS = {
    "theta": ((180.0 / math.pi, "looks like degrees (it turns about 57.3 times as fast as "
               "the wheel speeds make it turn): give radians"),),
    "speed": ((math.pi / 180.0, "the wheel speeds look like deg/s (the robot moves about "
               "57.3 times slower than they say): give rad/s"),
              (2 * math.pi / 60.0, "the wheel speeds look like rpm (the robot moves about "
               "9.55 times slower than they say): give rad/s"),
              (1e-3, "t looks like milliseconds (the robot moves about 1000 times slower "
               "than its wheel speeds say): give seconds"),
              (1e-6, "t looks like microseconds (the robot moves about 1e6 times slower "
               "than its wheel speeds say): give seconds"),
              (1e-9, "t looks like nanoseconds (the robot moves about 1e9 times slower "
               "than its wheel speeds say): give seconds"),
              (1e3, "t looks like kiloseconds or the speeds like mrad/s (the robot moves "
               "about 1000 times faster than its wheel speeds say)")),
}
"""Unit mistakes that the data reveal: the ratio measured/commanded motion and the message."""

UNIT_MATCH = 1.5
"""A measured ratio within this factor of a unit mistake's ratio is reported as it."""


@dataclass(frozen=True, eq=False)
class RecordedRun:
    """Samples of a recorded run, in the units of the model.

    Attributes
    ----------
    source : str
        The file (and topics) read, for messages.
    t : numpy.ndarray, shape (N,)
        Sample times, seconds.
    X : numpy.ndarray, shape (N, 3)
        Poses ``(x, y, theta)``: metres, metres, radians.
    D : numpy.ndarray, shape (N, 2)
        Wheel speeds ``(v_left, v_right)`` held from sample ``i`` to sample ``i + 1``, rad/s
        (the last row is not used).
    names : tuple of str
        What each of the 6 values is called in the source (columns or topic fields), for
        messages: ``(t, x, y, theta, v_left, v_right)``.
    notes : tuple of str
        Sentences for the report (how the source was read and converted).
    """

    source: str
    t: np.ndarray
    X: np.ndarray
    D: np.ndarray
    names: tuple[str, ...] = ("t", "x", "y", "theta", "v_left", "v_right")
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.t.shape[0])


@dataclass(frozen=True, eq=False)
class Segment:
    """A stretch of the run without a gap, on the learner's grid.

    Attributes
    ----------
    t : numpy.ndarray, shape (K + 1,)
        Grid times, seconds.
    X : numpy.ndarray, shape (K + 1, 3)
        Poses at the grid times.
    D : numpy.ndarray, shape (K, 2)
        Wheel speeds of the ``K`` transitions, rad/s.
    resampled : bool
        False if the segment was on the grid already (used sample for sample).
    first_sample : int
        Index of the segment's first sample in the recorded run.
    """

    t: np.ndarray
    X: np.ndarray
    D: np.ndarray
    resampled: bool
    first_sample: int

    @property
    def n_transitions(self) -> int:
        """Number of transitions ``K``."""
        return int(self.D.shape[0])


MAX_LOG_POSITION = 1e8
"""Largest position of a log, m (UTM coordinates are below 1e7 m): beyond it a float64
position cannot resolve one learner step of the robot (its spacing passes 1e-8 m)."""
MAX_LOG_HEADING = 1e6
"""Largest heading of a log, rad (160,000 turns of an unwrapped heading)."""
MAX_LOG_WHEEL_SPEED = 1e4
"""Largest wheel speed of a log, rad/s (ten times the scenario schema's bound)."""


def _check_magnitudes(run: RecordedRun) -> None:
    """Refuse finite values too large to be a robot's (a unit or a column mistake)."""
    names = run.names
    for block, offset, limit, unit in ((run.X[:, :2], 1, MAX_LOG_POSITION, "m"),
                                       (run.X[:, 2:3], 3, MAX_LOG_HEADING, "rad"),
                                       (run.D[:-1], 4, MAX_LOG_WHEEL_SPEED, "rad/s")):
        big = np.abs(block) > limit
        if big.any():
            rows, cols = np.nonzero(big)
            i, c = int(rows[0]), int(cols[0])
            raise LogError(f"{run.source}: {names[offset + c]}: {float(block[i, c])!r} at row "
                           f"{i} (t = {_t_text(run.t, i)}): beyond {limit:g} {unit}, not a robot's "
                           "value (a unit or column mistake?)")


def check_run(run: RecordedRun, robot) -> RecordedRun:
    """Check the samples (see the module's rules) and unwrap the heading.

    Parameters
    ----------
    run : RecordedRun
    robot : scenarios.schema.config.RobotSpec
        Its ``r``, ``R`` and wheel-speed limits bound the plausible motion.

    Returns
    -------
    RecordedRun
        The same samples with the heading unwrapped.

    Raises
    ------
    LogError
        Naming the source, the column (or field) and the row.
    """
    src, names = run.source, run.names
    N = run.n_samples
    if N < 2:
        raise LogError(f"{src}: {N} sample{'s' if N != 1 else ''}: a log needs at least two "
                       "(one transition)")
    values = (run.t[:, None], run.X, run.D[:-1])
    for block, offset in zip(values, (0, 1, 4), strict=True):
        finite = np.isfinite(block)
        if not finite.all():
            bad_rows, bad_cols = np.nonzero(~finite)
            i, c = int(bad_rows[0]), int(bad_cols[0])
            count = int((~finite).any(axis=1).sum())
            more = f" (and {count - 1} more rows)" if count > 1 else ""
            raise LogError(f"{src}: {names[offset + c]}: {block[i, c]} at row {i} (t = "
                           f"{_t_text(run.t, i)}){more}: every value must be finite")
    _check_magnitudes(run)
    D = run.D
    if not np.isfinite(D[-1]).all():          # the last speeds are not used: not an error
        D = D.copy()
        D[-1] = 0.0
    dt = np.diff(run.t)
    if (dt <= 0).any():
        i = int(np.nonzero(dt <= 0)[0][0])
        if dt[i] == 0:
            raise LogError(f"{src}: {names[0]}: duplicated timestamp {float(run.t[i])!r} s at rows "
                           f"{i} and {i + 1}: times must be strictly increasing")
        raise LogError(f"{src}: {names[0]}: not sorted: row {i + 1} (t = "
                       f"{float(run.t[i + 1])!r} s) comes after row {i} (t = "
                       f"{float(run.t[i])!r} s); sort the log by time")
    X = run.X.copy()
    _check_heading_units(run, dt, robot)
    X[:, 2] = np.unwrap(run.X[:, 2])
    out = RecordedRun(src, run.t, X, D, names, run.notes)
    _check_speed_units(out, dt, robot)
    return out


def _t_text(t: np.ndarray, i: int) -> str:
    return f"{float(t[i])!r} s" if np.isfinite(t[i]) else "?"


BLOCKS = 200
"""The unit checks compare sums over about this many blocks of consecutive transitions (the
noise of one transition averages out within a block)."""


def _blocks(v: np.ndarray) -> np.ndarray:
    size = max(1, v.shape[0] // BLOCKS)
    n = v.shape[0] // size * size
    return v[:n].reshape(-1, size).sum(axis=1)


def _ratio(measured: np.ndarray, commanded: np.ndarray) -> tuple[float, float]:
    """Least-squares ratio measured/commanded over blocks, and its R^2 (NaN if undetermined)."""
    measured, commanded = _blocks(measured), _blocks(commanded)
    cc = float(commanded @ commanded)
    if not cc > 0:
        return math.nan, math.nan
    s = float(measured @ commanded) / cc
    resid = measured - s * commanded
    mm = float(measured @ measured)
    return s, (1.0 - float(resid @ resid) / mm) if mm > 0 else math.nan


def _match(s: float, r2: float, kind: str) -> str | None:
    if not (math.isfinite(s) and s > 0 and r2 > 0.5):
        return None
    for factor, message in UNIT_FACTORS[kind]:
        if abs(math.log(s / factor)) < math.log(UNIT_MATCH):
            return message
    return None


def _check_heading_units(run: RecordedRun, dt: np.ndarray, robot) -> None:
    r, R = float(robot.r), float(robot.R)
    dth = np.diff(run.X[:, 2])
    ok = np.abs(dth) < math.pi / 2       # leave out wraps (of 2 pi, or of 360)
    dth = np.where(ok, dth, 0.0)
    cmd = 0.5 * r / R * (run.D[:-1, 1] - run.D[:-1, 0]) * dt   # the model's turn rate
    message = _match(*_ratio(dth, np.where(ok, cmd, 0.0)), "theta")
    if message is None:
        # faster than any wheel speed can turn it: 10 times the largest commandable yaw rate
        limit = 10 * 0.5 * r / R * (robot.wheel_speed_max - robot.wheel_speed_min)
        rate = np.abs(dth[ok]) / dt[ok]
        if rate.size and np.percentile(rate, 99) > limit and np.abs(run.X[:, 2]).max() > 7:
            message = (f"looks like degrees (it turns at {np.percentile(rate, 99):.3g} rad/s, "
                       f"more than 10 times the {limit / 10:.3g} rad/s the wheels can give): "
                       "give radians")
    if message is not None:
        raise LogError(f"{run.source}: {run.names[3]}: {message}")


def _check_speed_units(run: RecordedRun, dt: np.ndarray, robot) -> None:
    r = float(robot.r)
    theta = run.X[:-1, 2]
    step = np.diff(run.X[:, :2], axis=0)
    along = step[:, 0] * np.cos(theta) + step[:, 1] * np.sin(theta)
    cmd = 0.5 * r * (run.D[:-1, 0] + run.D[:-1, 1]) * dt
    if np.abs(cmd).sum() < 1e-3:     # the wheels barely turned: nothing to compare
        return
    message = _match(*_ratio(along, cmd), "speed")
    if message is not None:
        cols = f"{run.names[4]}, {run.names[5]}"
        raise LogError(f"{run.source}: {cols}: {message}")


def default_max_gap(t: np.ndarray, h: float) -> float:
    """Default gap length: ``GAP_FACTOR`` times the median interval, at least ``2 h``, s."""
    return max(GAP_FACTOR * float(np.median(np.diff(t))), 2.0 * h)


def split_at_gaps(run: RecordedRun, max_gap: float) -> list[tuple[int, int]]:
    """Cut the run where an interval exceeds ``max_gap``.

    Returns
    -------
    list of (int, int)
        ``(first, last)`` sample indices of each segment of at least two samples (a lone
        sample between two gaps makes no transition and is dropped).
    """
    cuts = np.nonzero(np.diff(run.t) > max_gap)[0]
    starts = np.concatenate(([0], cuts + 1))
    ends = np.concatenate((cuts, [run.n_samples - 1]))
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True) if b > a]


def resample(run: RecordedRun, first: int, last: int, h: float) -> Segment:
    """Put samples ``first..last`` on the grid of step ``h`` (the module's rule).

    Parameters
    ----------
    run : RecordedRun
        Checked (its heading unwrapped).
    first, last : int
        Sample indices of the segment, ``last > first``.
    h : float
        The learner's step, seconds.

    Returns
    -------
    Segment
    """
    t = run.t[first: last + 1]
    X = run.X[first: last + 1]
    D = run.D[first: last]
    dt = np.diff(t)
    if np.all(np.abs(dt - h) <= GRID_TOLERANCE * h):
        return Segment(t, X, D, False, first)
    K = int(math.floor((t[-1] - t[0]) / h * (1 + 1e-12) + 1e-9))
    grid = t[0] + h * np.arange(K + 1)
    Xg = np.empty((K + 1, 3))
    for c in range(3):
        Xg[:, c] = np.interp(grid, t, X[:, c])
    hold = np.searchsorted(t, grid[:-1], side="right") - 1
    return Segment(grid, Xg, D[np.clip(hold, 0, len(D) - 1)], True, first)
