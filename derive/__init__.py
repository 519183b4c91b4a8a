"""derive: URDF -> validated tree -> symbolic Slotine-Li regressor -> C code, and checks."""

from .codegen import GeneratedCode, c_identifier
from .errors import (
    ArmdynError,
    CompilerError,
    GeneratedCodeError,
    OptionError,
    UnsupportedJointError,
    URDFError,
    URDFStructureError,
    URDFSyntaxError,
    URDFValueError,
)
from .loader import CompiledModel, load
from .pipeline import derive, generate_code
from .reference import PinocchioReference, pinocchio_reference
from .regressor import SymbolicModel, build_model
from .tree import Body, KinematicTree, load_tree
from .verify import run_checks

__all__ = [
    "ArmdynError",
    "Body",
    "CompiledModel",
    "CompilerError",
    "GeneratedCode",
    "GeneratedCodeError",
    "KinematicTree",
    "OptionError",
    "PinocchioReference",
    "SymbolicModel",
    "URDFError",
    "URDFStructureError",
    "URDFSyntaxError",
    "URDFValueError",
    "UnsupportedJointError",
    "build_model",
    "c_identifier",
    "derive",
    "generate_code",
    "load",
    "load_tree",
    "pinocchio_reference",
    "run_checks",
]
