"""The solver backends; each satisfies :class:`drmpc.backend.Backend`.

* :class:`ClarabelQP`: the convex QP assembled once, data updated in place (the default of
  every convex controller);
* :class:`CvxpyLTVProblem` / :class:`CvxpyConicLTVProblem`: the same QP in cvxpy (the
  reference), and the general conic reformulation of the DR constraints;
* :class:`IpoptNLP`: the nonlinear program of :class:`drmpc.NonlinearMPC`.
"""

from drmpc.backends.clarabel_qp import ClarabelQP
from drmpc.backends.ipopt_nlp import IpoptNLP

__all__ = ["ClarabelQP", "CvxpyConicLTVProblem", "CvxpyLTVProblem", "IpoptNLP"]

_CVXPY_BACKENDS = ("CvxpyConicLTVProblem", "CvxpyLTVProblem")


def __getattr__(name: str):
    # the cvxpy backends are imported on first use: importing cvxpy costs about 0.6 s of CPU
    # in every process (a campaign's workers too), and the default backend does not need it
    if name in _CVXPY_BACKENDS:
        from drmpc.backends import cvxpy_ltv

        return getattr(cvxpy_ltv, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
