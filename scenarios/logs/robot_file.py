"""The robot file of ``drmpc learn``: the scenario schema's [robot], [timing], [learner].

The file is read with the scenario schema's own pydantic models
(:class:`scenarios.schema.config.RobotSpec`, :class:`~scenarios.schema.config.TimingSpec`,
:class:`~scenarios.schema.config.LearnerSettings`), so a key means what it means in a scenario and
is checked the same way. Every table is optional (its defaults are the scenario's). A whole
scenario file is a robot file too: its other tables are not used, except ``[noise]``, which
gives the learner's sub-Gaussian parameter when ``[learner]`` has no ``sigma`` (as in ``drmpc
run``); without ``[noise]``, ``learner.sigma`` (metres, of the per-step additive term ``h w``)
must be given. A key outside the scenario schema is an error, as in a scenario.

Example::

    [robot]
    r = 0.15          # wheel radius, m
    R = 0.4           # distance between the wheels, m

    [timing]
    h = 0.001         # the learner's step, s (the log is resampled to it)
    mpc_period = 0.05 # the radius is reported once per period

    [learner]
    T0 = 300
    sigma = 5e-4      # m, of h * w
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from pydantic import TypeAdapter, ValidationError

from scenarios.errors import printable
from scenarios.logs.errors import LogError
from scenarios.loop.build import build_noise
from scenarios.schema.config import (
    LearnerSettings,
    NoiseSpec,
    RobotSpec,
    Scenario,
    TimingSpec,
    format_validation_error,
)

__all__ = ["MAX_ROBOT_FILE_BYTES", "RobotFile", "load_robot_file"]

MAX_ROBOT_FILE_BYTES = 1 << 20
"""Largest robot file read, bytes (a robot file is a few hundred bytes)."""

_USED = {"robot": RobotSpec, "timing": TimingSpec, "learner": LearnerSettings}


@dataclass(frozen=True)
class RobotFile:
    """What ``drmpc learn`` needs of the robot: its tables, validated.

    Attributes
    ----------
    path : pathlib.Path
        The file read.
    robot : scenarios.schema.config.RobotSpec
        Wheel radius ``r`` and wheel distance ``R``, metres (and the limits, not used here).
    timing : scenarios.schema.config.TimingSpec
        ``h``: the learner's step, seconds; ``mpc_period``: the interval of the radius table.
    learner : scenarios.schema.config.LearnerSettings
        The learner's settings (``T0``, ``beta``, ``mode``, change detection, ...), its
        ``sigma`` filled in.
    sigma : float
        Sub-Gaussian parameter of the per-step additive term given to the learner, metres.
    """

    path: Path
    robot: RobotSpec
    timing: TimingSpec
    learner: LearnerSettings
    sigma: float


def _where(path: Path) -> str:
    return printable(str(path))


def load_robot_file(path: str | Path) -> RobotFile:
    """Read and validate a robot file.

    Parameters
    ----------
    path : str or pathlib.Path
        A TOML file with the tables ``[robot]``, ``[timing]``, ``[learner]`` (each optional),
        or a whole scenario file.

    Returns
    -------
    RobotFile

    Raises
    ------
    LogError
        One line naming the file and the field: no such file, not TOML, an unknown table or
        key, a value out of its range, no ``learner.sigma`` and no ``[noise]``.
    """
    path = Path(path)
    where = _where(path)
    if "\x00" in str(path):
        raise LogError(f"--robot {str(path)!r}: a path cannot contain NUL")
    try:
        if not path.exists():
            raise LogError(f"--robot {where}: no such file")
        if not path.is_file():
            raise LogError(f"--robot {where}: not a file (give a .toml robot file)")
        size = path.stat().st_size
        if size > MAX_ROBOT_FILE_BYTES:
            raise LogError(f"{where}: top level: file of {size} bytes exceeds "
                           f"{MAX_ROBOT_FILE_BYTES} (a robot file is a few hundred bytes)")
        data = tomllib.loads(path.read_text(encoding="utf-8").removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as err:
        raise LogError(f"{where}: not valid TOML: {err}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise LogError(f"{where}: cannot be read: {err}") from None
    except RecursionError:
        raise LogError(f"{where}: not valid TOML: nested too deeply") from None
    known = set(Scenario.model_fields)
    unknown = sorted(set(data) - known)
    if unknown:
        raise LogError(f"{where}: field '{printable(unknown[0])}': unknown field (a robot "
                       "file holds the scenario schema's [robot], [timing] and [learner] "
                       "tables)")
    parts = {}
    for key, model in _USED.items():
        table = data.get(key, {})
        if not isinstance(table, dict):
            raise LogError(f"{where}: field '{key}': must be a table, got "
                           f"{printable(repr(table))[:60]}")
        try:
            parts[key] = model.model_validate(table)
        except ValidationError as err:
            lines = format_validation_error(err, where).split("\n")
            raise LogError(lines[0].replace(f"{where}: field '", f"{where}: field '{key}.", 1)
                           .replace(f"{where}: top level", f"{where}: field '{key}'", 1)
                           ) from None
    kind = getattr(parts["robot"], "kind", "unicycle")
    if kind != "unicycle":
        raise LogError(f"{where}: field 'robot.kind': drmpc learn reads the logs of a "
                       f"differential drive (x, y, theta and wheel speeds): kind 'unicycle' "
                       f"only, got {kind!r}")
    learner = parts["learner"]
    if learner.sigma is not None:
        sigma = float(learner.sigma)
    elif "noise" in data:
        sigma = _sigma_from_noise(data, where, parts["timing"].h)
    else:
        raise LogError(f"{where}: field 'learner.sigma': missing (the sub-Gaussian parameter "
                       "of the per-step additive term h w, metres; or give the scenario's "
                       "[noise] table)")
    # the learner's settings with sigma filled in: scenarios.loop.build.build_learner takes this
    # object as it takes a scenario (it reads its robot, timing and learner)
    learner = learner.model_copy(update={"sigma": sigma})
    return RobotFile(path, parts["robot"], parts["timing"], learner, sigma)


def _sigma_from_noise(data: dict, where: str, h: float) -> float:
    """Return h times the sub-Gaussian parameter of the file's [noise] (as drmpc run)."""
    try:
        spec = TypeAdapter(NoiseSpec).validate_python(data["noise"])
    except ValidationError as err:
        line = format_validation_error(err, where).split("\n")[0]
        raise LogError(line.replace(f"{where}: field '", f"{where}: field 'noise.", 1)
                       .replace(f"{where}: top level", f"{where}: field 'noise'", 1)) from None
    return float(h * build_noise(spec).subgaussian_sigma)
