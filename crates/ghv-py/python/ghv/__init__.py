"""ghv: fuel-optimal ascent trajectories of the GHAME hypersonic vehicle.

The solver is Rust (the ``ghv`` workspace); this package is its Python front::

    import ghv
    sol = ghv.solve(ghv.Scenario(initial_altitude_ft=80_000))
    sol.final_weight_lb, sol.histories["altitude_ft"]
    ghv.plot([sol], "ascent.png")

    sc = ghv.Scenario(truth_density_factor=0.9)  # a dispersed truth atmosphere
    closed, open_ = ghv.simulate(sc), ghv.simulate(sc, open_loop=True)
    closed.targets_met, open_.altitude_error_ft
    ghv.plot([closed, open_], "dispersion.png")  # closed and open loop overlaid

    mc = ghv.campaign("campaign.toml", runs=200)  # Monte Carlo (ghv campaign), any executor
    mc.summary["success_lower_90"], mc.failed, mc.rerun(17), mc.plot("campaign.png")

Interface units are feet, ft/s, pounds, seconds, degrees and psf.
"""

from ghv import models
from ghv._campaign import CampaignResult, campaign
from ghv._ghv import (
    MAX_INTERVALS,
    ConvergenceError,
    InfeasibleError,
    ModelError,
    Scenario,
    ScenarioError,
    SimResult,
    SimulationError,
    Solution,
    __version__,
    simulate,
    solve,
    solve_many,
)
from ghv.plot import plot

__all__ = [
    "MAX_INTERVALS",
    "CampaignResult",
    "ConvergenceError",
    "InfeasibleError",
    "ModelError",
    "Scenario",
    "ScenarioError",
    "SimResult",
    "SimulationError",
    "Solution",
    "__version__",
    "campaign",
    "models",
    "plot",
    "simulate",
    "solve",
    "solve_many",
]
