"""The packaged scenarios by name, and the sets ``--scenario`` expands (light to import:
the command line lists them without loading the simulator)."""

from __future__ import annotations

from importlib import resources

PAPER = ("paper-cos", "paper-sin")
"""The paper's two scenarios (``--scenario paper``)."""
SWEEPS = ("sweep-L", "sweep-payload", "sweep-eps")
"""The sweeps that ``--scenario all`` adds."""
ARMS = ("arms-ur5", "arms-panda", "arms-kinova", "arms-z1")
"""The paper's question on real arms (``--scenario arms``; not in ``all``, which stays the
paper's fast study on arm3): every law on four example-robot-data arms, each the
:data:`ANY_ARM` scenario on its robot."""
ANY_ARM = "any-arm"
"""The robot-aware scenario: everything robot-specific derived from the model. ``--scenario
arms`` with ``--model``, and ``--model`` without ``--scenario``, run it on that model."""


def available() -> list[str]:
    """Names of the packaged scenarios, sorted."""
    folder = resources.files("armdyn.sim").joinpath("scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json"))
