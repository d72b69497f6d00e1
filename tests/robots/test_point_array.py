import numpy as np
import pytest

from robots.errors import ShapeError
from robots.validation import point_array


def test_point_array_accepts_planar_points_and_names_the_argument():
    np.testing.assert_array_equal(point_array([[0, 1], [2, 3]], "path"), [[0.0, 1.0], [2.0, 3.0]])
    for bad, match in (([[0, 1], [2, 3]], r"polygon must have shape \(W >= 3, 2\)"),
                       ([[0, 1, 2]] * 3, r"polygon must have shape"),
                       ([["a", "b"]] * 3, r"polygon must be numeric"),
                       ([[0, 1], [2, np.nan], [3, 4]], r"polygon must be finite")):
        with pytest.raises(ShapeError, match=match):
            point_array(bad, "polygon", min_rows=3)
