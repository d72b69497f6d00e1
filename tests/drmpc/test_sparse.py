"""drmpc.sparse against scipy.sparse: the same values, bit for bit (issue 22)."""

import numpy as np
import pytest
import scipy.sparse as sp

from drmpc import MPCConfig
from drmpc.cost import MPCCost
from drmpc.layout import DecisionLayout
from drmpc.sparse import SparseRows, csc_from_triplets


def _random_pattern(rng, shape, nnz):
    flat = rng.choice(shape[0] * shape[1], size=nnz, replace=False)
    vals = rng.standard_normal(nnz) * 10.0 ** rng.integers(-3, 4, nnz)
    return flat // shape[1], flat % shape[1], vals


@pytest.mark.parametrize("seed", range(5))
def test_products_and_gram_match_scipy_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    shape = (40, 30)
    r, c, v = _random_pattern(rng, shape, 120)
    ours = SparseRows(r, c, v, shape)
    ref = sp.csr_matrix((v, (r, c)), shape=shape)
    x, y = rng.standard_normal(shape[1]), rng.standard_normal(shape[0])
    assert np.array_equal(ours.matvec(x), ref @ x)
    assert np.array_equal(ours.transpose().matvec(y), ref.T.tocsr() @ y)
    assert np.array_equal(ours.toarray(), ref.toarray())
    P_ref = sp.triu(2.0 * (ref.T.tocsr() @ ref), format="csc")
    P = ours.gram_upper(2.0)
    assert np.array_equal(P.indptr, P_ref.indptr) and np.array_equal(P.indices, P_ref.indices)
    assert np.array_equal(P.data, P_ref.data)


def test_csc_from_triplets_keeps_explicit_zeros_and_rejects_duplicates():
    mat, order = csc_from_triplets([1, 0, 1], [0, 1, 1], [0.0, 2.0, 3.0], (2, 2))
    assert mat.nnz == 3 and np.array_equal(mat.toarray(), [[0.0, 2.0], [0.0, 3.0]])
    assert np.array_equal(mat.data, np.array([0.0, 2.0, 3.0])[order])
    with pytest.raises(ValueError, match="duplicate"):
        csc_from_triplets([0, 0], [1, 1], [1.0, 2.0], (2, 2))


@pytest.mark.parametrize("levels", [1, 2])
def test_the_cost_matrices_are_scipys(levels):
    cfg = MPCConfig(horizon=7)
    cost = MPCCost(cfg, DecisionLayout(7, 3, 2, 4, levels), (0, 1), 2, trust=True)
    G = sp.csr_matrix((cost.G.vals, (cost.G.rows, cost.G.cols)), shape=cost.G.shape)
    P_ref = sp.triu(2.0 * (G.T.tocsr() @ G), format="csc")
    P = cost.clarabel_P()
    assert np.array_equal(P.indices, P_ref.indices) and np.array_equal(P.data, P_ref.data)
    g = np.random.default_rng(0).standard_normal(cost.n_rows)
    q, const = cost.clarabel_q(g)
    assert np.array_equal(q, cost.c - 2.0 * (G.T.tocsr() @ g)) and const == float(g @ g)
    z = np.random.default_rng(1).standard_normal(cost.layout.size)
    r = G @ z - g
    assert cost.value(z, g) == float(r @ r + cost.c @ z)
