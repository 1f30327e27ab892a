"""ghv: fuel-optimal ascent trajectories of the GHAME hypersonic vehicle.

The solver is Rust (the ``ghv`` workspace); this package is its Python front::

    import ghv
    sol = ghv.solve(ghv.Scenario(initial_altitude_ft=80_000))
    sol.final_weight_lb, sol.histories["altitude_ft"]
    ghv.plot([sol], "ascent.png")

Interface units are feet, ft/s, pounds, seconds, degrees and psf.
"""

from ghv import models
from ghv._ghv import (
    MAX_INTERVALS,
    ConvergenceError,
    ModelError,
    Scenario,
    ScenarioError,
    Solution,
    __version__,
    solve,
    solve_many,
)
from ghv.plot import plot

__all__ = [
    "MAX_INTERVALS",
    "ConvergenceError",
    "ModelError",
    "Scenario",
    "ScenarioError",
    "Solution",
    "__version__",
    "models",
    "plot",
    "solve",
    "solve_many",
]
