"""Type stubs of the compiled module vibrosync._core (re-exported by vibrosync)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt
import pandas as pd

__version__: str

class ScenarioError(ValueError):
    """A scenario (or a change of it) breaks a rule; the message is the command line's."""

    path: Optional[str]
    """Field path of the first violated rule, e.g. ``rotor[1].mass`` (None: no field)."""
    value: Optional[str]
    """The value found, as written."""
    rule: Optional[str]
    """The rule it breaks, e.g. ``must be > 0``."""
    errors: List[Tuple[str, str, str]]
    """Every violated rule as (path, value, rule)."""

class SimulationError(RuntimeError):
    """The integrator failed."""

    t: float
    """Time of the failure, s."""

class SweepError(ValueError):
    """A sweep description is invalid, or its directory holds another sweep."""

    path: Optional[str]
    value: Optional[str]
    rule: Optional[str]
    errors: List[Tuple[str, str, str]]

class Scenario:
    """A machine and its run: the scenario as written and its validated model.

    Scenario(source): a built-in name, a path to a TOML file, a TOML text or a dict with the
    TOML structure (docs/scenario-format.md; SI units: kg, m, s, N/m, V, Hz).
    """

    def __init__(self, source: Union[str, os.PathLike, Mapping[str, Any]]) -> None: ...
    @staticmethod
    def from_toml(text: str) -> "Scenario": ...
    @staticmethod
    def from_file(path: Union[str, os.PathLike]) -> "Scenario": ...
    @staticmethod
    def builtin(name: str) -> "Scenario": ...
    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> "Scenario": ...
    def to_toml(self) -> str:
        """The scenario as TOML text (reads back to the same machine)."""
    def to_dict(self) -> Dict[str, Any]:
        """The scenario as a dict with the TOML structure."""
    def with_params(self, params: Mapping[str, Any]) -> "Scenario":
        """A validated variant with parameters set by path ({"rotor[1].mass": 6.0, "r_psi": 0.8})."""
    def get(self, path: str) -> float:
        """The present value of a parameter by path, in the scenario's unit."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def derived(self) -> Dict[str, float]:
        """Derived quantities (natural frequencies in Hz, damping ratios, r_psi, ...)."""
    def __eq__(self, other: object) -> bool: ...

class SimResult:
    """Everything a run gives."""

    summary: Dict[str, Any]
    """summary.json as a dict (scenario, parameters, derived, modes, windows, energy, solver)."""
    trajectory: Dict[str, npt.NDArray[np.float64]]
    """trajectory.csv's columns (``t_s``, ``speed1_rpm``, ``phase_1_2_unwrapped_deg``, ``phase_1_2_wrapped_deg``, ...), shape (n,)."""
    t: npt.NDArray[np.float64]
    """Sample times, s, shape (n,)."""
    q: npt.NDArray[np.float64]
    """Body coordinates x, y, z (m), psi, theta, rz (rad), shape (n, 6)."""
    phi: npt.NDArray[np.float64]
    """Rotor angles, rad, shape (n, rotors)."""
    omega: npt.NDArray[np.float64]
    """Rotor speeds, rad/s, shape (n, rotors)."""
    torque: npt.NDArray[np.float64]
    """Motor torques, N m, shape (n, motors)."""
    current: npt.NDArray[np.float64]
    """Motor currents, A, shape (n, motors)."""
    @property
    def windows(self) -> List[Dict[str, Any]]:
        """One dict per schedule interval (speeds r/min, phases deg, synchronized, motion)."""
    @property
    def energy(self) -> Dict[str, float]:
        """Energy balance of the run, J."""
    @property
    def solver(self) -> Dict[str, Any]:
        """method, rtol, max_step_s (s), steps, rejected_steps, rhs_evaluations, wall_seconds."""
    def to_pandas(self) -> pd.DataFrame:
        """The trajectory with trajectory.csv's columns, on the same arrays (no copy)."""

class SweepPlan:
    """A resolved sweep (docs/sweeps.md); picklable (a worker needs no file)."""

    def __init__(self, source: Union[str, os.PathLike, Mapping[str, Any]]) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def fingerprint(self) -> str: ...
    @property
    def compute(self) -> str: ...
    @property
    def axes(self) -> List[Tuple[str, List[float]]]: ...
    def values(self, i: int) -> List[float]: ...
    def scenario(self, i: int) -> Scenario: ...
    def __len__(self) -> int: ...

def builtin_scenarios() -> List[str]: ...
def simulate(scenario: Scenario, rtol: Optional[float] = None) -> SimResult:
    """Simulate a scenario; GIL released; Ctrl-C raises KeyboardInterrupt within ~50 ms."""
def analyze(scenario: Scenario, general: bool = False) -> Dict[str, Any]:
    """The averaged theory, as ``vibrosync analyze --json`` writes it."""
def check(scenario: Scenario, along: Sequence[str] = ()) -> Dict[str, Any]:
    """The design check's findings, as ``vibrosync check`` embeds them in report.html."""
def stability(scenario: Scenario) -> Dict[str, Any]:
    """The exact stability (docs/stability.md), as ``vibrosync stability --json`` writes it:
    per motor configuration the full model's periodic orbit (period_s, speed_rpm, phases_deg),
    its Floquet multipliers (mu as {re, im}, modulus, rate_per_s, frequency_rad_per_s, mode), the verdict and the
    comparison with the averaged theory."""

class _SweepStore:
    def __init__(self, plan: SweepPlan, out: Optional[str] = None) -> None: ...
    def todo(self) -> List[int]: ...
    @property
    def skipped(self) -> int: ...
    def add(self, rows: List[Tuple[int, List[Tuple[str, str]]]]) -> int: ...
    def finish(self) -> str: ...

def _sweep_local(
    plan: SweepPlan, out: Optional[str] = None, threads: Optional[int] = None, shard: Optional[str] = None
) -> Tuple[str, int, int]: ...
def _evaluate_batch(plan: SweepPlan, indices: List[int]) -> List[Tuple[int, List[Tuple[str, str]]]]: ...
