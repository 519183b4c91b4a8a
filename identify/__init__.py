"""armdyn's identification: excitation trajectories, least squares on the base parameters,
the physically consistent estimate and an identified URDF (issue 11)."""

from ..derive._lazy import lazy_exports

_EXPORTS = {
    "ConsistentEstimate": "consistent",
    "Estimate": "estimate",
    "Excitation": "excite",
    "Fourier": "excite",
    "IdentModel": "regression",
    "LogError": "errors",
    "MotionLog": "log",
    "Sensitivity": "sensitivity",
    "armature_estimates": "regression",
    "compare_starts": "adaptive",
    "consistent_estimate": "consistent",
    "derivatives": "filtering",
    "identified_theta": "adaptive",
    "ident_model": "regression",
    "limits_of": "excite",
    "nominal_torque": "excite",
    "ols": "estimate",
    "optimize": "excite",
    "random_trajectory": "excite",
    "read_log": "log",
    "samples": "log",
    "wls": "estimate",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
