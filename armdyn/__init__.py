"""armdyn: from a robot's URDF to verified, fast, embeddable dynamics code."""

from derive.errors import ArmdynError

__version__ = "0.1.0"

__all__ = ["ArmdynError", "__version__"]
