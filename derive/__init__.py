"""derive: URDF -> validated tree -> symbolic Slotine-Li regressor -> C code, and checks.

Names are imported on first use, so that a command-line start stays quick.
"""

from ._lazy import lazy_exports

_EXPORTS = {
    "ArmdynError": "errors",
    "Body": "tree",
    "CompiledModel": "loader",
    "CompilerError": "errors",
    "DeriveOptions": "options",
    "DuplicateElementError": "errors",
    "DynamicsError": "errors",
    "GeneratedCode": "codegen",
    "GeneratedCodeError": "errors",
    "KinematicTree": "tree",
    "Manifest": "manifest",
    "NotPositiveDefiniteError": "errors",
    "OptionError": "errors",
    "OutputInTheWayError": "errors",
    "OutputWriteError": "errors",
    "PinocchioReference": "reference",
    "SymbolicModel": "regressor",
    "URDFError": "errors",
    "URDFStructureError": "errors",
    "URDFSyntaxError": "errors",
    "URDFValueError": "errors",
    "UnknownElementError": "errors",
    "UnsupportedJointError": "errors",
    "VerifyReport": "verify_report",
    "build_model": "regressor",
    "c_identifier": "codegen",
    "derive": "pipeline",
    "edited_files": "library",
    "folder_model": "pipeline",
    "generate_code": "pipeline",
    "load": "loader",
    "load_tree": "reader",
    "pinocchio_reference": "reference",
    "run_checks": "verify",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
