"""Third hostile corpus, class "robot logs for ``drmpc learn``".

Written from the user's side (issue 21): a drive log truncated, with wrong or misspelt
columns, non-monotone or repeated times, NaN, values no robot has, binary garbage, a pipe,
``/dev/zero``, a sparse 20 GB file, a BOM, CRLF line ends; robot files without ``sigma``,
of a bicycle, binary, with ``h = nan``. What must hold: exit code 2 with one line naming the
log (or robot file) and the column, no traceback, ``--out`` untouched; or, for what a log
may legitimately look like (a BOM, CRLF, a last row cut short), success. Regression of this
pass: a log whose positions were 1e300 (a column or unit mistake) was learned from, and
``alpha`` reported, with exit code 0; numbers in the messages read ``np.float64(0.3)``.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import app, assert_refused, fingerprint, runner  # noqa: E402

ROBOT = ("[robot]\nr = 0.15\nR = 0.4\n[timing]\nh = 0.001\nmpc_period = 0.05\n"
         "[learner]\nT0 = 100\nsigma = 5e-4\n")
HEADER = "t,x,y,theta,v_left,v_right"


def drive(n=400, dt=1e-3):
    """A smooth turn: columns t, x, y, theta, v_left, v_right."""
    t = np.arange(n) * dt
    vl, vr = np.full(n, 5.0), np.full(n, 5.5)
    v, om = 0.15 * (vl + vr) / 2, 0.15 * (vr - vl) / 0.8
    th = om * t
    return [t, v * t * np.cos(th), v * t * np.sin(th), th, vl, vr]


def table(cols, header=HEADER):
    rows = [",".join(repr(float(c[i])) for c in cols) for i in range(len(cols[0]))]
    return "\n".join([header, *rows]) + "\n"


def changed(fn, header=HEADER):
    def make(path):
        cols = drive()
        fn(cols)
        path.write_text(table(cols, header))
    return make


def text(content):
    def make(path):
        path.write_bytes(content() if callable(content) else content)
    return make


def setrow(col, row, value):
    return lambda c: c[col].__setitem__(row, value)


# (id, log name, how to make it, robot file, words of the error line; None: success)
CASES = [
    ("good", "log.csv", changed(lambda c: None), ROBOT, None),
    ("last-row-cut-short", "log.csv", text(lambda: table(drive())[:-20].encode()), ROBOT,
     ["log.csv", "columns"]),
    ("byte-order-mark", "log.csv", text(lambda: ("\ufeff" + table(drive())).encode()), ROBOT,
     None),
    ("crlf", "log.csv", text(lambda: table(drive()).replace("\n", "\r\n").encode()), ROBOT,
     None),
    ("empty", "log.csv", text(b""), ROBOT, ["log.csv"]),
    ("header-only", "log.csv", text(HEADER.encode() + b"\n"), ROBOT, ["log.csv"]),
    ("one-row", "log.csv", text(b"t,x,y,theta,v_left,v_right\n0,0,0,0,1,1\n"), ROBOT,
     ["log.csv"]),
    ("heading-misspelt", "log.csv", changed(lambda c: None, "t,x,y,heading,v_left,v_right"),
     ROBOT, ["theta"]),
    ("time-goes-back", "log.csv", changed(lambda c: c[0].__setitem__(300, c[0][100])), ROBOT,
     ["log.csv", "t", "0.1 s"]),
    ("time-repeated", "log.csv", changed(lambda c: c[0].__setitem__(301, c[0][300])), ROBOT,
     ["log.csv", "t", "0.3 s"]),
    ("x-nan", "log.csv", changed(setrow(1, 200, math.nan)), ROBOT, ["log.csv", "x"]),
    ("speed-infinite", "log.csv", changed(setrow(4, 200, math.inf)), ROBOT,
     ["log.csv", "v_left"]),
    ("x-1e300", "log.csv", changed(lambda c: c[1].__setitem__(slice(None), c[1] + 1e300)),
     ROBOT, ["log.csv", "x", "1e+300"]),
    ("y-2e8-metres", "log.csv", changed(lambda c: c[2].__setitem__(slice(None), c[2] + 2e8)),
     ROBOT, ["log.csv", "y"]),
    ("heading-1e9-rad", "log.csv", changed(setrow(3, 5, 1e9)), ROBOT, ["log.csv", "theta"]),
    ("wheel-speed-1e6", "log.csv", changed(setrow(5, 7, 1e6)), ROBOT, ["log.csv", "v_right"]),
    ("time-in-ms", "log.csv", changed(lambda c: c[0].__setitem__(slice(None), c[0] * 1000)),
     ROBOT, ["log.csv"]),
    ("heading-in-degrees", "log.csv",
     changed(lambda c: c[3].__setitem__(slice(None), np.degrees(c[3]))), ROBOT, ["theta"]),
    ("binary-garbage", "log.csv", text(bytes(range(256)) * 200), ROBOT, ["log.csv"]),
    ("parquet-garbage", "log.parquet", text(b"PAR1" + bytes(range(256)) * 8), ROBOT,
     ["log.parquet"]),
    ("mcap-garbage", "log.mcap", text(b"\x89MCAP0\r\n" + bytes(range(256)) * 8), ROBOT,
     ["log.mcap"]),
    ("unknown-extension", "log.txt", changed(lambda c: None), ROBOT, ["log.txt"]),
    ("ragged-rows", "log.csv",
     text(b"t,x,y,theta,v_left,v_right\n0,0,0,0,1,1\n0.001,0,0\n0.002,0,0,0,1,1,5\n"), ROBOT,
     ["log.csv"]),
    ("words-among-numbers", "log.csv",
     text(b"t,x,y,theta,v_left,v_right\n0,0,0,0,1,1\n0.001,abc,0,0,1,1\n0.002,0,0,0,1,1\n"),
     ROBOT, ["log.csv"]),
    ("a-pipe", "log.csv", lambda p: os.mkfifo(p), ROBOT, ["log.csv"]),
    ("dev-zero", "log.csv", lambda p: p.symlink_to("/dev/zero"), ROBOT, ["log.csv"]),
    ("sparse-20-gb", "log.csv", lambda p: open(p, "wb").truncate(20 << 30), ROBOT,
     ["log.csv"]),
    ("robot-without-sigma", "log.csv", changed(lambda c: None),
     ROBOT.replace("sigma = 5e-4\n", ""), ["sigma"]),
    ("robot-a-bicycle", "log.csv", changed(lambda c: None),
     ROBOT.replace("R = 0.4\n", 'R = 0.4\nkind = "bicycle"\nwheelbase = 0.3\n'), ["kind"]),
    ("robot-binary", "log.csv", changed(lambda c: None), bytes(range(256)), ["robot.toml"]),
    ("robot-h-nan", "log.csv", changed(lambda c: None), ROBOT.replace("h = 0.001", "h = nan"),
     ["h"]),
]


@pytest.mark.parametrize(("name", "make", "robot", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_a_bad_log_is_refused_by_file_and_column(tmp_path, name, make, robot, needles):
    (tmp_path / "robot.toml").write_bytes(robot if isinstance(robot, bytes) else robot.encode())
    make(tmp_path / name)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    before = fingerprint(out)
    result = runner.invoke(app, ["learn", str(tmp_path / name), "--robot",
                                 str(tmp_path / "robot.toml"), "-o", str(out), "--no-figures"])
    if needles is None:
        assert result.exit_code == 0, result.output
        assert (out / "alpha.csv").is_file() and (out / "keep.txt").read_text() == "x"
        return
    assert_refused(result, needles, f"drmpc learn {name}")
    assert "np.float64" not in result.output
    assert fingerprint(out) == before
