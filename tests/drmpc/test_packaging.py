import subprocess
import sys

import cvxpy as cp
import pytest

from drmpc import MPCConfig, NotDPPError
from drmpc.backends import CvxpyLTVProblem
from drmpc.cost import MPCCost
from drmpc.layout import DecisionLayout


def test_importing_drmpc_never_imports_learning_or_scenarios():
    code = ("import sys, drmpc; bad = [m for m in sys.modules "
            "if m.split('.')[0] in ('learning', 'scenarios')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_importing_robots_or_learning_does_not_import_casadi_or_cvxpy():
    code = ("import sys, robots, learning; bad = [m for m in sys.modules "
            "if m.split('.')[0] in ('casadi', 'cvxpy', 'drmpc', 'scenarios')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def _cost(cfg):
    return MPCCost(cfg, DecisionLayout(cfg.horizon, 3, 2, 2), (0, 1), 2)


def test_built_problem_is_dpp_and_a_non_dpp_problem_is_refused_at_build_time():
    cfg = MPCConfig(horizon=3)
    assert CvxpyLTVProblem(cfg, _cost(cfg)).problem.is_dpp()

    class _NotDPP(CvxpyLTVProblem):
        def _cost(self):
            # a product of two parameters is not DPP
            return super()._cost() + self.d_prev[0] * self.x0[0] * cp.sum(self.D)

    with pytest.raises(NotDPPError):
        _NotDPP(cfg, _cost(cfg))
