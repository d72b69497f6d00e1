"""The solver backends; each satisfies :class:`drmpc.backend.Backend`.

* :class:`ClarabelQP`: the convex QP assembled once, data updated in place (the default of
  every convex controller);
* :class:`CvxpyLTVProblem` / :class:`CvxpyConicLTVProblem`: the same QP in cvxpy (the
  reference), and the general conic reformulation of the DR constraints;
* :class:`IpoptNLP`: the nonlinear program of :class:`drmpc.NonlinearMPC`;
* :func:`conic_worst_case_cvar` / :func:`conic_worst_case_cvar_constraint`: the conic form of
  the worst-case CVaR in cvxpy (:mod:`drmpc.backends.cvxpy_cvar`), the reference of the closed
  form.

Every name is loaded from its module on first use: the modules written in cvxpy
(``cvxpy_ltv``, ``cvxpy_cvar``, the only ones of :mod:`drmpc` that import it) cost about
0.6-0.9 s of CPU to import, and ``import drmpc`` (the controllers reach their backend as
``backends.ClarabelQP``) loads none of the four.
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:   # for the type checker; at run time __getattr__ below
    from drmpc.backends.clarabel_qp import ClarabelQP
    from drmpc.backends.cvxpy_cvar import conic_worst_case_cvar, conic_worst_case_cvar_constraint
    from drmpc.backends.cvxpy_ltv import CvxpyConicLTVProblem, CvxpyLTVProblem
    from drmpc.backends.ipopt_nlp import IpoptNLP

__all__ = ["ClarabelQP", "CvxpyConicLTVProblem", "CvxpyLTVProblem", "IpoptNLP",
           "conic_worst_case_cvar", "conic_worst_case_cvar_constraint"]

_MODULE_OF = {
    "ClarabelQP": "clarabel_qp", "IpoptNLP": "ipopt_nlp",
    "CvxpyConicLTVProblem": "cvxpy_ltv", "CvxpyLTVProblem": "cvxpy_ltv",
    "conic_worst_case_cvar": "cvxpy_cvar", "conic_worst_case_cvar_constraint": "cvxpy_cvar",
}


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    # on demand (PEP 562): cvxpy (0.6-0.9 s of CPU) only for its backends, and no backend
    # module for a process that builds no controller (drmpc scenarios, a refused input)
    value = getattr(importlib.import_module(f"drmpc.backends.{module}"), name)
    globals()[name] = value   # later accesses are plain attribute lookups
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
