"""The backend contract: keyword-only result types, named failure cases, one protocol."""

import dataclasses
import math

import numpy as np
import pytest

from drmpc import HalfSpace, MPCConfig, UnicycleModel
from drmpc.backend import Backend, RawSolve, StepData, Tightening
from drmpc.backends import ClarabelQP, CvxpyLTVProblem, IpoptNLP
from drmpc.cost import MPCCost
from drmpc.layout import DecisionLayout


def test_result_types_are_built_by_keyword_only():
    with pytest.raises(TypeError):
        RawSolve(False, "failed")  # positional construction must fail
    with pytest.raises(TypeError):
        Tightening(np.zeros((2, 1)))
    assert dataclasses.fields(StepData)[0].kw_only


def test_named_constructors_keep_the_solver_status_for_the_solvers_own_status():
    nc = RawSolve.not_called("non-finite tightening")
    assert (nc.ok, nc.status, nc.solver_status, nc.reason) == (
        False, "not_called", "", "non-finite tightening")
    err = RawSolve.solver_error("IPOPT raised")
    assert (err.status, err.solver_status, err.reason) == ("solver_error", "", "IPOPT raised")
    f = RawSolve.failed("MaxIterations", solve_time=0.5, iterations=3)
    assert (f.status, f.solver_status, f.reason, f.iterations) == ("failed", "MaxIterations",
                                                                   "", 3)
    assert f.X is None and math.isnan(f.cost)
    ok = RawSolve.solved(accurate=False, solver_status="AlmostSolved", X=np.zeros((2, 3)),
                         D=np.zeros((1, 2)), slack=np.array([[-1e-9, 0.2]]),
                         slack_physical=np.array([[0.0, -2e-9]]), cost=1.5,
                         solve_time=1e-3, iterations=7)
    assert ok.ok and ok.status == "optimal_inaccurate" and ok.slack.min() == 0.0
    assert ok.slack_physical.min() == 0.0


def test_every_backend_satisfies_the_protocol():
    cfg = MPCConfig(horizon=3)
    cost = MPCCost(cfg, DecisionLayout(3, 3, 2, 1), (0, 1), 2)
    for backend in (ClarabelQP(cfg, cost), CvxpyLTVProblem(cfg, cost),
                    IpoptNLP(UnicycleModel(), cfg, MPCCost(cfg, cost.layout, (0, 1), 2,
                                                           trust=False),
                             [], [HalfSpace((0, 1), 1.0)])):
        assert isinstance(backend, Backend)
