import subprocess
import sys

import cvxpy as cp
import pytest

from drmpc import MPCConfig, NotDPPError
from drmpc.ltv_problem import CvxpyLTVProblem


def test_importing_drmpc_never_imports_learning_or_scenarios():
    code = ("import sys, drmpc; bad = [m for m in sys.modules "
            "if m.split('.')[0] in ('learning', 'scenarios')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_built_problem_is_dpp_and_a_non_dpp_problem_is_refused_at_build_time():
    assert CvxpyLTVProblem(MPCConfig(horizon=3), 2).problem.is_dpp()

    class _NotDPP(CvxpyLTVProblem):
        def _tracking_cost(self):
            # a product of two parameters is not DPP
            return super()._tracking_cost() + self.d_prev[0] * self.d_nom[0, 0] * cp.sum(self.D)

    with pytest.raises(NotDPPError):
        _NotDPP(MPCConfig(horizon=3), 2)
