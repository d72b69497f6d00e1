"""What the default path does without scipy (issue 22: its import costs 0.3-0.5 s of CPU in
every process, more than building a controller), and the stand-ins against scipy."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.special import lambertw, ndtri

from drmpc.risk.split import normal_isf
from learning.change import _chernoff_root, chow_threshold


@pytest.mark.parametrize("level", np.concatenate([np.logspace(-12, -0.31, 60),
                                                  [0.0025, 0.01, 0.025, 0.05, 0.1, 0.2]]))
def test_normal_isf_is_scipys_quantile_within_a_few_ulps(level):
    assert normal_isf(level) == pytest.approx(float(-ndtri(level)), rel=1e-15, abs=0)


@pytest.mark.parametrize("c", np.logspace(-2, np.log10(700), 40))
def test_chernoff_root_is_the_lower_lambert_branch(c):
    u = _chernoff_root(c)
    assert u == pytest.approx(float(-lambertw(-math.exp(-1.0 - c), k=-1).real), rel=1e-14)
    assert abs(u - 1.0 - math.log(u) - c) <= 1e-13 * c


def test_chow_threshold_bounds_by_hand():
    # chernoff: y = q u with (y/q)^(q/2) exp(-(y - q)/2) = level
    for q, level in ((2, 1e-3), (3, 0.01)):
        y = chow_threshold(q, level, "chernoff")
        assert (y / q) ** (q / 2) * math.exp(-(y - q) / 2) == pytest.approx(level, rel=1e-12)


def test_a_default_closed_loop_does_not_import_scipy():
    code = ("import sys\n"
            "from scenarios.loop.closed_loop import run_scenario\n"
            "from scenarios.analysis.evaluation import run_metrics\n"
            "from scenarios.schema.config import load_scenario\n"
            "sc = load_scenario('three_zones')\n"
            "data = sc.model_dump(); data['timing']['duration'] = 0.5\n"
            "r = run_scenario(type(sc).model_validate(data), 'drmpc', 0)\n"
            "run_metrics(r)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('scipy', 'networkx')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
