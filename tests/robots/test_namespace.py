"""The math namespaces agree, and the symbolic sinc and its derivatives are accurate at 0."""

from fractions import Fraction
from math import factorial

import casadi as ca
import numpy as np
import pytest

from robots.namespace import NUMPY, PYMATH, casadi_namespace


def _sinc_series(x: float, derivative: int, terms: int = 40) -> float:
    """sin(x)/x = sum_k (-1)^k x^(2k) / (2k+1)! and its derivatives, in exact arithmetic."""
    q = Fraction(x)
    total = Fraction(0)
    for k in range(terms):
        power = 2 * k - derivative
        if power < 0:
            continue
        coeff = Fraction((-1) ** k, factorial(2 * k + 1))
        for i in range(derivative):
            coeff *= 2 * k - i
        total += coeff * q ** power
    return float(total)


POINTS = [0.0, 1e-300, 1e-12, -1e-8, 1e-6, 1e-3, -0.05, 0.0999999, 0.1, 0.1000001, 0.3, -1.0,
          2.5]


@pytest.mark.parametrize("x", POINTS)
def test_sinc_of_every_namespace_matches_the_exact_series(x):
    ref = _sinc_series(x, 0)
    assert PYMATH.sinc(x) == pytest.approx(ref, rel=2e-16, abs=0)
    assert float(NUMPY.sinc(x)) == pytest.approx(ref, rel=4e-16, abs=0)
    CA = casadi_namespace()
    s = ca.SX.sym("s")
    f = ca.Function("f", [s], [CA.sinc(s), ca.gradient(CA.sinc(s), s),
                               ca.hessian(CA.sinc(s), s)[0]])
    val, d1, d2 = (float(v) for v in f(x))
    assert val == pytest.approx(ref, rel=4e-16, abs=0)
    # derivatives: sin(x)/x differentiated naively loses ~1e-16/|x|^k near 0; the series does not
    assert d1 == pytest.approx(_sinc_series(x, 1), rel=1e-12, abs=1e-16)
    assert d2 == pytest.approx(_sinc_series(x, 2), rel=1e-12, abs=1e-16)


def test_numpy_stack_broadcasts_components_along_the_last_axis():
    out = NUMPY.stack([np.zeros((4, 1)), np.ones((1, 3)), 2.0])
    assert out.shape == (4, 3, 3) and np.all(out[..., 2] == 2.0) and np.all(out[..., 1] == 1.0)
    assert PYMATH.stack([1.0, 2.0]).tolist() == [1.0, 2.0]
