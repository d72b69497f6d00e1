"""Read a CSV or Parquet log into a :class:`~scenarios.logs.trajectory.RecordedRun`, in batches.

Columns (names exactly as written, other columns ignored):

* ``t`` (s), ``x``, ``y`` (m), ``theta`` (rad);
* the wheel speeds ``v_left``, ``v_right`` (rad/s), held from that row to the next; or, when
  those are absent, the body velocity commands ``v`` (m/s) and ``omega`` (rad/s,
  counter-clockwise), converted with the robot's ``r`` and ``R`` into the wheel speeds that
  give them in the model (``u1 = r (v_left + v_right) / 2``, turn rate ``r (v_right - v_left)
  / (2 R)``): ``v_left = (v - R omega) / r``, ``v_right = (v + R omega) / r``.

Both formats are read in batches (pyarrow's streaming CSV reader, Parquet row groups in
batches of :data:`BATCH_ROWS`), straight into float64 arrays: 600,000 rows take about 30 MB.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from pyarrow import csv

from scenarios.errors import printable
from scenarios.logs.errors import LogError
from scenarios.logs.trajectory import RecordedRun

__all__ = ["BATCH_ROWS", "POSE_COLUMNS", "read_table"]

POSE_COLUMNS = ("t", "x", "y", "theta")
"""Columns every table log has."""
WHEEL_COLUMNS = ("v_left", "v_right")
BODY_COLUMNS = ("v", "omega")
BATCH_ROWS = 65536
"""Rows per Parquet batch."""
CSV_BLOCK_BYTES = 1 << 22
"""Bytes per block of the streaming CSV reader."""


def _columns(names: list[str], where: str) -> tuple[tuple[str, ...], bool]:
    """Return the six columns to read, and whether the commands are body velocities."""
    have = set(names)
    missing = [c for c in POSE_COLUMNS if c not in have]
    body = False
    if set(WHEEL_COLUMNS) <= have:
        cmd = WHEEL_COLUMNS
    elif set(BODY_COLUMNS) <= have:
        cmd, body = BODY_COLUMNS, True
    else:
        missing += [c for c in WHEEL_COLUMNS if c not in have]
    if missing:
        shown = ", ".join(printable(n) for n in names[:12]) or "none"
        extra = " (or v, omega)" if any(c in WHEEL_COLUMNS for c in missing) else ""
        raise LogError(f"{where}: missing column{'s' if len(missing) > 1 else ''} "
                       f"{', '.join(missing)}{extra}; the columns are: {shown}")
    return (*POSE_COLUMNS, *cmd), body


def _convert(cols: list[np.ndarray], body: bool, robot) -> tuple[np.ndarray, ...]:
    t, x, y, th, a, b = cols
    X = np.column_stack((x, y, th))
    if body:
        r, R = float(robot.r), float(robot.R)
        D = np.column_stack(((a - R * b) / r, (a + R * b) / r))
    else:
        D = np.column_stack((a, b))
    return t, X, D


def read_table(path: Path, robot) -> RecordedRun:
    """Read a ``.csv`` or ``.parquet`` log (the columns of the module's list).

    Parameters
    ----------
    path : pathlib.Path
    robot : scenarios.schema.config.RobotSpec
        ``r`` and ``R`` convert body velocity commands.

    Returns
    -------
    RecordedRun
        Not yet checked (:func:`scenarios.logs.trajectory.check_run`).

    Raises
    ------
    LogError
        Naming the file and the column: not a table of that format, empty, a missing
        column, a value that is not a number.
    """
    where = printable(str(path))
    if path.stat().st_size == 0:
        raise LogError(f"{where}: empty file")
    if path.suffix.lower() == ".parquet":
        chunks, names, body = _read_parquet(path, where)
    else:
        chunks, names, body = _read_csv(path, where)
    cols = [np.concatenate([c[i] for c in chunks]) if chunks else np.empty(0)
            for i in range(6)]
    t, X, D = _convert(cols, body, robot)
    notes = [f"Read {len(t)} rows of {where} (columns {', '.join(names)})."]
    if body:
        notes.append("The commands were body velocities (v, omega), converted to wheel "
                     f"speeds with r = {robot.r:g} m, R = {robot.R:g} m: v_left = (v - R "
                     "omega) / r, v_right = (v + R omega) / r.")
    return RecordedRun(where, t, X, D, names, tuple(notes))


def _read_csv(path: Path, where: str):
    try:
        reader = csv.open_csv(path, read_options=csv.ReadOptions(block_size=CSV_BLOCK_BYTES))
        names = list(reader.schema.names)
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError) as err:
        raise LogError(f"{where}: {_csv_problem(err, [])}") from None
    cols, body = _columns(names, where)
    reader.close()
    try:
        reader = csv.open_csv(
            path, read_options=csv.ReadOptions(block_size=CSV_BLOCK_BYTES),
            convert_options=csv.ConvertOptions(
                include_columns=list(cols), column_types={c: pa.float64() for c in cols}))
        chunks = [_batch(batch, cols) for batch in reader]
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError) as err:
        raise LogError(f"{where}: {_csv_problem(err, names)}") from None
    return chunks, cols, body


def _csv_problem(err: Exception, names: list[str]) -> str:
    """Return the error of pyarrow with the column named rather than numbered."""
    text = _first_line(err)
    m = re.search(r"CSV column #(\d+)", text)
    if m and int(m.group(1)) < len(names):
        col = printable(names[int(m.group(1))])
        value = re.search(r"invalid value '([^']*)'", text)
        if value:
            return f"{col}: not a number: {printable(value.group(1))[:40]!r}"
        return f"{col}: {text}"
    return f"not a CSV table of numbers: {text[:160]}"


def _first_line(err: Exception) -> str:
    return printable(str(err).strip().split("\n")[0])[:300]


def _batch(batch, cols) -> list[np.ndarray]:
    out = []
    for c in cols:
        col = batch.column(c)
        out.append(col.to_numpy(zero_copy_only=False).astype(float, copy=False)
                   if col.null_count == 0 else
                   col.fill_null(float("nan")).to_numpy(zero_copy_only=False))
    return out


def _read_parquet(path: Path, where: str):
    try:
        pf = pq.ParquetFile(path)
        names = list(pf.schema_arrow.names)
    except (pa.ArrowInvalid, pa.ArrowTypeError, OSError) as err:
        raise LogError(f"{where}: not a Parquet file: {_first_line(err)}") from None
    cols, body = _columns(names, where)
    for c in cols:
        kind = pf.schema_arrow.field(c).type
        if not (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
            raise LogError(f"{where}: {printable(c)}: holds {kind}, not numbers")
    try:
        chunks = [_batch(b.cast(pa.schema([pa.field(c, pa.float64()) for c in cols])), cols)
                  for b in pf.iter_batches(batch_size=BATCH_ROWS, columns=list(cols))]
    except (pa.ArrowInvalid, pa.ArrowTypeError, OSError) as err:
        raise LogError(f"{where}: cannot read: {_first_line(err)}") from None
    return chunks, cols, body
