"""armdyn's simulator: the paper's robust adaptive law with fixed and fuzzy L on generated
dynamics (plant, controller, C loop, numpy reference loop, scenarios, study)."""

from .config import Result, RunConfig
from .controller import RobustAdaptive, lyapunov
from .errors import DivergenceError, ScenarioError
from .fuzzy import FuzzyConfig, FuzzyGain
from .plant import Plant, loaded_theta, payload_theta
from .reference import run_reference
from .scenario import RunSpec, Scenario, load_scenario, resolve, runs
from .simloop import run_c
from .study import run_study, write_study
from .trajectory import Sinusoids

__all__ = [
    "DivergenceError",
    "FuzzyConfig",
    "FuzzyGain",
    "Plant",
    "Result",
    "RobustAdaptive",
    "RunConfig",
    "RunSpec",
    "Scenario",
    "ScenarioError",
    "Sinusoids",
    "load_scenario",
    "loaded_theta",
    "lyapunov",
    "payload_theta",
    "resolve",
    "run_c",
    "run_reference",
    "run_study",
    "runs",
    "write_study",
]
