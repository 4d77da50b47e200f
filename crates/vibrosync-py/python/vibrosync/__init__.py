"""vibrosync from Python: self-synchronization of eccentric rotors driven by induction (or DC)
motors on an elastically supported rigid body.

    >>> import vibrosync
    >>> s = vibrosync.Scenario("paper-fig9")
    >>> r = vibrosync.simulate(s)                  # GIL released; Ctrl-C stops it
    >>> r.windows[1]["phase_deg"]                  # 2alpha after motor 2 is switched off, deg
    >>> df = r.to_pandas()                         # trajectory.csv's columns, no copy
    >>> vibrosync.analyze(s)["configurations"][0]  # the averaged theory, as `analyze --json`
    >>> vibrosync.sweep("paper-regions", out="out/regions")   # points.csv as a DataFrame

Units: SI in scenarios (kg, m, s, N/m, V, Hz); the results name their units in their keys
(`speed1_rpm`, `phase_deg`, `electrical_input_j`). docs/python.md has the whole API.
"""

from ._core import (
    Scenario,
    ScenarioError,
    SimResult,
    SimulationError,
    SweepError,
    SweepPlan,
    __version__,
    analyze,
    builtin_scenarios,
    check,
    simulate,
    stability,
)
from ._sweep import sweep

__all__ = [
    "Scenario",
    "ScenarioError",
    "SimResult",
    "SimulationError",
    "SweepError",
    "SweepPlan",
    "__version__",
    "analyze",
    "builtin_scenarios",
    "check",
    "simulate",
    "stability",
    "sweep",
]
