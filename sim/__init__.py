"""armdyn's simulator: the paper's robust adaptive law with fixed and fuzzy L on generated
dynamics (plant, the C loop that runs the generated controllers, scenarios, study)."""

from ..derive._lazy import lazy_exports

_EXPORTS = {
    "Diagnosis": "diagnose",
    "DivergenceError": "errors",
    "FuzzyConfig": "fuzzy",
    "LoopGains": "tuning",
    "Plant": "plant",
    "Result": "config",
    "RunConfig": "config",
    "RunMetrics": "metrics",
    "RunSpec": "scenario",
    "Scenario": "scenario",
    "ScenarioError": "errors",
    "ScenarioSettings": "scenario_settings",
    "Sinusoids": "trajectory",
    "WorkerError": "errors",
    "apply_fix": "advice",
    "bandwidth_gains": "tuning",
    "derived_gamma": "gamma",
    "diagnose": "diagnose",
    "load_scenario": "scenario",
    "loaded_theta": "plant",
    "payload_theta": "plant",
    "resolve": "scenario",
    "run_c": "simloop",
    "run_many": "pool",
    "run_study": "study",
    "runs": "scenario",
    "sampled_radius": "linearized",
    "tip_link": "payload",
    "write_study": "study",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
