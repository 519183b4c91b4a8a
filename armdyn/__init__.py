"""armdyn: from a robot's URDF to verified, fast, embeddable dynamics code.

Subpackages:

- :mod:`armdyn.derive`: URDF -> validated tree (``reader``, ``tree``, ``tree_checks``) ->
  symbolic model (``regressor``, ``recursion``, ``crba``, ``coriolis``, ``forward``,
  ``floating``, ``mimic``, ``params``) -> C through the entry-point registry
  (``entry_points``, ``codegen``, ``cemit``) -> the checked, compiled model (``library``,
  ``loader``, ``fastcall``, ``casadi_api``) and its checks against Pinocchio (``verify``).
- :mod:`armdyn.identify`: motion logs, least squares, the physically consistent estimate,
  excitation trajectories.
- :mod:`armdyn.sim`: plants, control laws, the fuzzy gain, scenarios and the C closed loop.

Top-level modules: the command line (``cli``), the paper's study (``study``), the packaged
robot (``packaged``) and the ownership and atomic writing of every command's output folder
(``outputs``, ``atomic_write``).
"""

from .derive.errors import ArmdynError

__version__ = "0.1.0"

__all__ = ["ArmdynError", "__version__"]
