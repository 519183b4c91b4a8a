"""armdyn: from a robot's URDF to verified, fast, embeddable dynamics code.

Subpackages: :mod:`armdyn.derive` (URDF -> symbolic model -> C, loading, checks) and
:mod:`armdyn.sim` (the adaptive-control workbench).
"""

from .derive.errors import ArmdynError

__version__ = "0.1.0"

__all__ = ["ArmdynError", "__version__"]
