"""armdyn's generated controllers: each control law defined once, symbolically
(:mod:`armdyn.controller.laws`), generated as a self-contained real-time C library
(``armdyn controller``), and run from Python or by the simulator through the same step
(:func:`load`)."""

from ..derive._lazy import lazy_exports

_EXPORTS = {
    "LAW_NAMES": "law_spec",
    "Controller": "loader",
    "LawFunctions": "laws",
    "LawSpec": "law_spec",
    "StepError": "loader",
    "Structure": "law_spec",
    "build_law": "laws",
    "controller_files": "generate",
    "law_controller": "cached",
    "law_spec": "law_spec",
    "load": "loader",
    "run_law": "params",
    "run_params": "params",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
