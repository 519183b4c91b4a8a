"""armdyn's simulator: the paper's robust adaptive law with fixed and fuzzy L on generated
dynamics (plant, controller, C loop, numpy reference loop, scenarios, study)."""

from ..derive._lazy import lazy_exports

_EXPORTS = {
    "ComputedTorque": "baselines",
    "Diagnosis": "diagnose",
    "DivergenceError": "errors",
    "FuzzyConfig": "fuzzy",
    "FuzzyGain": "fuzzy",
    "LoopGains": "tuning",
    "PDGravity": "baselines",
    "Plant": "plant",
    "Result": "config",
    "RobustAdaptive": "controller",
    "RunConfig": "config",
    "RunMetrics": "metrics",
    "RunSpec": "scenario",
    "Scenario": "scenario",
    "ScenarioError": "errors",
    "ScenarioSettings": "scenario_settings",
    "Sinusoids": "trajectory",
    "SlotineLi": "baselines",
    "WorkerError": "errors",
    "apply_fix": "advice",
    "bandwidth_gains": "tuning",
    "derived_gamma": "baselines",
    "diagnose": "diagnose",
    "load_scenario": "scenario",
    "loaded_theta": "plant",
    "lyapunov": "controller",
    "payload_theta": "plant",
    "resolve": "scenario",
    "run_c": "simloop",
    "run_many": "pool",
    "run_reference": "reference",
    "run_study": "study",
    "runs": "scenario",
    "sampled_radius": "linearized",
    "tip_link": "payload",
    "write_study": "study",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
