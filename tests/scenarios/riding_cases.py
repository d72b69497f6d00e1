"""The riding cell shared by the stage-margin statistical tests (calibration_riding)."""

from scenarios.campaigns.calibration import classify_instants
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import load_scenario


def riding_violations(stage_margins: str, beta: float, seeds) -> tuple[int, int]:
    """Run the DR-MPC on ``calibration_riding`` and count its steady riding instants.

    Returns ``(n, k)``: the steady instants after the warm-up and before x = 13 m, where the
    reference (y = 0.7) lies beyond the centre's bound, and those of them whose next
    instant has the centre beyond the bound (a per-period violation).
    """
    sc = load_scenario("calibration_riding")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(
        update={"beta": beta, "stage_margins": stage_margins})})
    n = k = 0
    for seed in seeds:
        r = run_scenario(sc, "drmpc", seed)
        cls = classify_instants(r.zone, r.steps_per_period, r.n_solves, sc.learner.T0)
        counted = (cls == "steady") & (r.status != "warmup") & (r.x_mpc[:, 0] < 13.0)
        n += int(counted.sum())
        k += int((counted & (r.x_next_mpc[:, 1] > 0.5 - sc.robot.body_radius)).sum())
    return n, k
