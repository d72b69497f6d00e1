"""The run budget's instants count a moving obstacle where it is expected to be (issue 18)."""

from scenarios.loop.run_instants import expected_instants
from scenarios.schema.config import parse_scenario


def _doc(obstacle):
    return {"name": "tiny", "start": {"pose": [0.0, 0.0, 0.0]},
            "goal": {"position": [4.0, 0.0]},
            "road": {"edges": [{"normal": [0.0, 1.0], "offset": 1.0},
                               {"normal": [0.0, -1.0], "offset": 1.0}]},
            "obstacles": [obstacle], "noise": {"kind": "gaussian", "sigma": 0.5},
            "timing": {"duration": 4.0}, "controller": {"cruise_speed": 1.0}}


def test_expected_instants_follow_a_moving_obstacle_by_hand():
    """Path y = 0, x = t (1 m/s, a sample every 0.05 s). The crosser starts at (2, -1) and
    walks at 0.5 m/s across: at t its centre is (2, -1 + 0.5 t), within 0.1 m of the body
    (radius 0.2 + body 0.2) where (t - 2)^2 + (0.5 t - 1)^2 <= 0.25, |t - 2| <= 0.447:
    t in 1.60..2.40, 17 samples; 17 x 1.5 = 25.5 -> 26. Standing at its start it would be
    1 m from the path: never within reach, MIN_INSTANTS = 10."""
    walker = {"center": [2.0, -1.0], "radius": 0.2, "velocity": [0.0, 0.5]}
    assert expected_instants(parse_scenario(_doc(walker))) == 26
    standing = {"center": [2.0, -1.0], "radius": 0.2}
    assert expected_instants(parse_scenario(_doc(standing))) == 10
