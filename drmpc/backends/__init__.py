"""The solver backends; each satisfies :class:`drmpc.backend.Backend`.

* :class:`ClarabelQP`: the convex QP assembled once, data updated in place (the default of
  every convex controller);
* :class:`CvxpyLTVProblem` / :class:`CvxpyConicLTVProblem`: the same QP in cvxpy (the
  reference), and the general conic reformulation of the DR constraints;
* :class:`IpoptNLP`: the nonlinear program of :class:`drmpc.NonlinearMPC`.
"""

from drmpc.backends.clarabel_qp import ClarabelQP
from drmpc.backends.cvxpy_ltv import CvxpyConicLTVProblem, CvxpyLTVProblem
from drmpc.backends.ipopt_nlp import IpoptNLP

__all__ = ["ClarabelQP", "CvxpyConicLTVProblem", "CvxpyLTVProblem", "IpoptNLP"]
