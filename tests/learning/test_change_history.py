"""The learner's record of detected changes (learning.change_history, PLearner.change_history)."""

import numpy as np
import pytest

from learning import ChangeDetection, PLearner
from learning.change_history import CHANGE_RECORD, ChangeRecorder

SLIPPERY, SANDY = (4.0, 0.0), (-6.0, 0.0)


def test_recorder_keeps_the_last_detections_and_freezes_its_arrays():
    rec = ChangeRecorder(p=2, keep=3)
    assert rec.history(5).jumps.shape == (0, 2)
    for i in range(5):
        rec.record(10 * i, np.array([1.0, 2.0]), np.array([1.0 + i, 2.0 - i]))
    h = rec.history(60)
    assert h.t == 60 and h.n_changes == 5
    assert h.times.tolist() == [20, 30, 40]
    assert h.jumps.tolist() == [[2.0, -2.0], [3.0, -3.0], [4.0, -4.0]]
    with pytest.raises(ValueError):
        h.jumps[0, 0] = 1.0
    assert CHANGE_RECORD >= 8


def test_learner_without_detection_has_no_history(sim):
    pred, X, D = sim.open_loop(100, 0)
    L = PLearner(pred, T0=200, sigma=sim.SIGMA)
    sim.feed(L, X, D)
    assert L.change_history is None
    assert L.ambiguity_set(D[-1]).change_history is None


@pytest.mark.statistical(false_alarm=1e-3)
def test_recorded_jump_is_the_change_of_the_weights(sim, seed_offset):
    """slippery -> sandy at step 400 (alpha* moves by (1, -1, 0)); 20 runs, default settings.

    Claims: a run records exactly one change, after the border, with probability >= 0.915
    (test_change: an alarm before it <= 0.035, a miss within 200 steps <= 0.05), so at least
    15 of 20 do except with probability 4e-4 (binomial); the median recorded jump of the
    moved components is within 0.3 of the true one (the estimate after the cut, from the
    kept transitions, has sd about 0.1-0.2, the median of 15 or more about 0.05: 6 sd).
    Measured on seed offset 0: 20 of 20, median (0.92, -0.92, 0.01), sd 0.11.
    """
    c, N = 400, 20
    pred = None
    found = []
    for i in range(N):
        pred, X, D = sim.open_loop(c + 200, 95_000 + seed_offset * 100 + i,
                                   lambda k: SLIPPERY if k < c else SANDY)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA, change_detection=ChangeDetection())
        sim.feed(L, X, D)
        h = L.change_history
        assert h.t == L.t and h.n_changes == L.n_changes
        if L.n_changes == 1 and h.times[0] > c:
            found.append(h.jumps[0])
            amb = L.ambiguity_set(D[-1])
            assert amb.change_history.jumps.tolist() == h.jumps.tolist()
    true = pred.alpha_star(SANDY) - pred.alpha_star(SLIPPERY)
    assert len(found) >= 15, len(found)
    moved = np.abs(true) > 0.1
    assert moved.any()
    med = np.median(np.array(found), axis=0)
    assert np.all(np.abs(med - true)[moved] < 0.3), (med, true)
