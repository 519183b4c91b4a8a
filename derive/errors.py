"""Errors raised by armdyn: one base class, subclasses that carry their data.

Every message is one line that names the file (or option), the element and what to do.
The command-line interface prints ``str(err)`` and exits with ``err.exit_code``.
"""

from __future__ import annotations


def plain(value: object) -> object:
    """A numpy scalar as the Python number it holds (``0.08``, never ``np.float64(0.08)``
    in a message); anything else unchanged."""
    item = getattr(value, "item", None)
    if type(value).__module__ == "numpy" and getattr(value, "ndim", None) == 0 and item:
        return item()
    return value


class ArmdynError(Exception):
    """Base class of every error armdyn raises on purpose (user errors)."""

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class URDFError(ArmdynError):
    """A URDF file cannot be used.

    Attributes:
        path: the URDF file, as given by the user.
        element: the offending element, e.g. ``joint 'elbow'`` or ``<robot>``.
        hint: what the user should change.
    """

    def __init__(self, path: object, element: str, problem: str, hint: str) -> None:
        self.path = str(path)
        self.element = element
        self.problem = problem
        self.hint = hint
        super().__init__(f"{self.path}: {element}: {problem}; {hint}")


class URDFSyntaxError(URDFError):
    """The file is not well-formed XML, is empty, too large or uses forbidden XML features."""


class URDFStructureError(URDFError):
    """The kinematic tree is broken: missing or duplicate links, loops, several roots."""


class UnknownElementError(URDFStructureError):
    """An element a URDF parser would skip: misspelled (``<axsi>``) or misplaced.

    Raised by default for a near-miss of an element that decides the dynamics (``<axsi>``,
    ``<inertail>``), where ``--lenient-urdf`` makes it a warning; for any other such element
    under ``--strict-urdf`` only.

    Attributes:
        tag: the element's tag, e.g. ``axsi``.
        suggestion: the likely intended tag (``axis``), or None.
    """

    def __init__(
        self,
        path: object,
        element: str,
        problem: str,
        tag: str,
        suggestion: str | None = None,
        other: str = "or derive without --strict-urdf",
    ) -> None:
        self.tag = tag
        self.suggestion = suggestion
        fix = (
            f"rename it <{suggestion}>"
            if suggestion is not None
            else "remove it or move it where URDF reads it"
        )
        super().__init__(path, element, problem, f"{fix}, {other}")


class DuplicateElementError(URDFStructureError):
    """An element that may appear once appears several times (two ``<mass>``, ...).

    Raised under ``--strict-urdf`` only; otherwise a warning says the first is used.

    Attributes:
        tag: the repeated tag.
        count: how often it appears.
    """

    def __init__(self, path: object, element: str, problem: str, tag: str, count: int) -> None:
        self.tag = tag
        self.count = count
        super().__init__(
            path,
            element,
            problem,
            "keep one (armdyn and urdfdom use the first) or derive without --strict-urdf",
        )


class URDFValueError(URDFError):
    """A number is missing, not a number, non-finite or physically impossible."""


class ImpossibleInertiaError(URDFValueError):
    """Link inertias that no rigid body has (``--inertia-check strict``), all named at once.

    Attributes:
        links: the offending links' names, in the tree's order.
    """

    def __init__(
        self, path: object, links: tuple[str, ...], element: str, problem: str, hint: str
    ) -> None:
        self.links = tuple(links)
        super().__init__(path, element, problem, hint)


class UnsupportedJointError(URDFError):
    """A joint type that armdyn cannot model (floating, planar, unknown)."""


class OptionError(ArmdynError):
    """A bad command-line option or function argument.

    Attributes:
        option: the option's name, e.g. ``--name``.
        value: the value given.
    """

    def __init__(self, option: str, value: object, hint: str) -> None:
        self.option = option
        self.value = value
        self.hint = hint
        super().__init__(f"{option}={plain(value)!r}: {hint}")


class DynamicsError(ArmdynError):
    """The dynamics have no answer at the given state and parameters (not a bad option:
    a simulation that reaches such a state has blown up)."""


class NotPositiveDefiniteError(DynamicsError):
    """M(q; θ) is not positive definite, so there is no q̈: θ is not physically consistent,
    or joints move only massless links (``NAME_forward_dynamics`` returned −3).

    Attributes:
        entry_point: the function that found it.
    """

    def __init__(self, entry_point: str) -> None:
        self.entry_point = entry_point
        super().__init__(
            f"theta: {entry_point}: M(q; theta) is not positive definite; pass "
            "physically consistent parameters (positive masses and inertias; "
            "no massless subtree)"
        )


class GeneratedCodeError(ArmdynError):
    """A generated-code folder is missing, incomplete, stale or fails to compile."""

    def __init__(self, path: object, hint: str) -> None:
        self.path = str(path)
        self.hint = hint
        super().__init__(f"{self.path}: {hint}")


class CompilerError(GeneratedCodeError):
    """The C compiler failed or is missing; ``output`` keeps its last lines."""

    def __init__(self, path: object, hint: str, output: str = "") -> None:
        self.output = output
        super().__init__(path, hint)


class OutputWriteError(GeneratedCodeError):
    """The output folder cannot be written: permissions, a full disk, a symlinked lock file.

    The previous content of the folder, if any, is left as it was.
    """


class OutputInTheWayError(OutputWriteError):
    """Something that armdyn may not replace is where an output folder should go.

    Raised before any work starts (and again right before the swap); nothing is changed.

    Attributes:
        path: the output path, as given.
        obstacle: what is in the way, e.g. ``a regular file`` or ``a folder armdyn did not
            write (no manifest.json with armdyn's signature)``.
        extra: for an armdyn folder holding other files, their names (sorted).
        changed: for an armdyn folder, the files whose content differs from what armdyn
            wrote (sorted): the user's now, replaced only with ``--force``.
    """

    MOVE_AWAY = (
        "armdyn replaces only folders it wrote itself, so nothing was changed: move "
        "it away or choose another --out"
    )

    def __init__(
        self,
        path: object,
        obstacle: str,
        extra: tuple[str, ...] = (),
        changed: tuple[str, ...] = (),
        hint: str = MOVE_AWAY,
    ) -> None:
        self.obstacle = obstacle
        self.extra = tuple(extra)
        self.changed = tuple(changed)
        super().__init__(path, f"{obstacle}; {hint}")
