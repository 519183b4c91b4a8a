"""Checks a URDF's raw XML before any URDF parser sees it.

Hostile files are stopped here: too large, empty, not XML, DTDs and entities (XXE,
entity-expansion bombs), wrong root, missing or malformed numbers. Every error names the
file and the element. Nothing of the file's content beyond element names is echoed.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from lxml import etree

from .errors import URDFStructureError, URDFSyntaxError, URDFValueError

MAX_URDF_BYTES = 16 * 1024 * 1024
"""Largest URDF accepted (16 MiB); real robot descriptions are far smaller."""

MAX_MAGNITUDE = 1e9
"""Largest magnitude accepted in origins, axes, masses and inertias (SI units); larger values
are unit mistakes and would overflow the generated expressions."""

_MAX_NAME_ECHO = 60
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A decimal number as URDF parsers read it (ASCII digits only, no ``_``, no hex)."""
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_DTD_MARKERS = tuple(
    m.encode(enc)
    for m in ("<!DOCTYPE", "<!ENTITY")
    for enc in ("utf-8", "utf-16-le", "utf-16-be", "utf-32-le", "utf-32-be")
)


def read_urdf_xml(path: str | os.PathLike[str]) -> tuple[bytes, etree._Element]:
    """Read and parse a URDF file safely.

    Args:
        path: the URDF file.

    Returns:
        The file's bytes and the parsed ``<robot>`` element.

    Raises:
        URDFSyntaxError: the file is missing, unreadable, empty, too large or not safe XML.
    """
    p = Path(path)
    if not p.is_file():
        raise URDFSyntaxError(
            path, "file", "does not exist or is not a file", "give the path of a .urdf file"
        )
    size = p.stat().st_size
    if size > MAX_URDF_BYTES:
        raise URDFSyntaxError(
            path,
            "file",
            f"is {size} bytes, more than {MAX_URDF_BYTES}",
            "a URDF this large is not supported; strip embedded data",
        )
    try:
        data = p.read_bytes()
    except OSError as err:
        raise URDFSyntaxError(
            path, "file", f"cannot be read ({err.strerror})", "check its permissions"
        ) from err
    if not data.strip():
        raise URDFSyntaxError(path, "file", "is empty", "give a URDF with a <robot> element")
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        huge_tree=False,
        remove_comments=True,
        dtd_validation=False,
    )
    try:
        root = etree.fromstring(data, parser=parser)
    except (etree.LxmlError, ValueError, LookupError) as err:
        if any(marker in data for marker in _DTD_MARKERS):  # e.g. an undefined external entity
            _reject_dtd(path, err)
        line = getattr(err, "lineno", None) or (getattr(err, "position", None) or (None,))[0]
        where = f"line {line}" if line else "file"
        text = str(err).lower()
        if isinstance(err, LookupError) or "unsupported encoding" in text:
            raise URDFSyntaxError(
                path,
                where,
                "declares an encoding the XML parser does not know",
                "save the file as UTF-8 (or declare ISO-8859-1)",
            ) from err
        if "utf-8" in text or "invalid bytes in character encoding" in text:
            raise URDFSyntaxError(
                path,
                where,
                "is not valid UTF-8 text",
                "save the file as UTF-8 or declare its encoding",
            ) from err
        raise URDFSyntaxError(
            path,
            where,
            "is not well-formed XML",
            "fix the XML (truncated file or stray character?)",
        ) from err
    if root is None:
        raise URDFSyntaxError(path, "file", "is not well-formed XML", "give a URDF file")
    docinfo = root.getroottree().docinfo
    if docinfo.internalDTD is not None or docinfo.externalDTD is not None or docinfo.doctype:
        _reject_dtd(path)
    if any(isinstance(el, etree._Entity) for el in root.iter()):
        raise URDFSyntaxError(
            path, "entity reference", "entities are not allowed", "expand the entities"
        )
    if not isinstance(root.tag, str) or etree.QName(root).localname != "robot":
        raise URDFStructureError(
            path,
            f"<{_tag(root)}>",
            "the root element is not <robot>",
            "a URDF's root element must be <robot name=...>",
        )
    if etree.QName(root).namespace:
        raise URDFStructureError(
            path,
            "<robot xmlns>",
            "puts the URDF in an XML namespace",
            'URDF elements have no namespace; remove xmlns="..."',
        )
    _check_foreign(path, root)
    _check_numbers(path, root)
    return data, root


_XINCLUDE_NS = ("http://www.w3.org/2001/XInclude", "http://www.w3.org/2003/XInclude")


def _check_foreign(path: object, root: etree._Element) -> None:
    """No XInclude (it could pull in other files) and no unexpanded xacro macros."""
    for el in root.iter(etree.Element):
        ns = etree.QName(el).namespace or ""
        if ns in _XINCLUDE_NS:
            raise URDFSyntaxError(
                path,
                f"<xi:{_tag(el)}>",
                "XInclude is not allowed",
                "paste the included content into the URDF",
            )
        if "xacro" in ns:
            raise URDFSyntaxError(
                path,
                f"<xacro:{_tag(el)}>",
                "is an unexpanded xacro macro",
                "run xacro on the file first and derive its output",
            )


def _reject_dtd(path: object, cause: BaseException | None = None) -> None:
    err = URDFSyntaxError(
        path,
        "<!DOCTYPE>",
        "DTDs and entities are not allowed",
        "remove the DOCTYPE and expand any entities (run xacro first)",
    )
    raise err from cause


def element_label(el: etree._Element) -> str:
    """A short label for an element: ``joint 'elbow' <axis>``, quoting at most 60 chars."""
    owner: etree._Element | None = el
    while owner is not None and _tag(owner) not in ("link", "joint"):
        owner = owner.getparent()
    if owner is None:
        return f"<{_tag(el)}>"
    label = f"{_tag(owner)} {quote_name(owner.get('name'))}"
    return label if owner is el else f"{label} <{_tag(el)}>"


def quote_name(name: str | None) -> str:
    """Quote a URDF name for a one-line message (control characters escaped, shortened)."""
    if name is None:
        return "(no name)"
    text = name if len(name) <= _MAX_NAME_ECHO else name[:_MAX_NAME_ECHO] + "..."
    return repr(text)


def _tag(el: etree._Element) -> str:
    return etree.QName(el).localname if isinstance(el.tag, str) else "?"


# Attributes that must hold numbers: (element tag, attribute, count, bounded by MAX_MAGNITUDE).
_NUMERIC = (
    ("origin", "xyz", 3, True),
    ("origin", "rpy", 3, False),
    ("axis", "xyz", 3, True),
    ("mass", "value", 1, True),
    ("inertia", "ixx", 1, True),
    ("inertia", "ixy", 1, True),
    ("inertia", "ixz", 1, True),
    ("inertia", "iyy", 1, True),
    ("inertia", "iyz", 1, True),
    ("inertia", "izz", 1, True),
    ("limit", "lower", 1, False),
    ("limit", "upper", 1, False),
    ("limit", "effort", 1, False),
    ("limit", "velocity", 1, False),
    ("mimic", "multiplier", 1, False),
    ("mimic", "offset", 1, False),
    ("dynamics", "damping", 1, False),
    ("dynamics", "friction", 1, False),
    ("calibration", "rising", 1, False),
    ("calibration", "falling", 1, False),
    ("safety_controller", "soft_lower_limit", 1, False),
    ("safety_controller", "soft_upper_limit", 1, False),
    ("safety_controller", "k_position", 1, False),
    ("safety_controller", "k_velocity", 1, False),
)
_REQUIRED = {("mass", "value"), ("axis", "xyz")} | {
    ("inertia", k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
}


def parse_floats(
    path: object, el: etree._Element, attr: str, count: int, bound: float | None = None
) -> list[float] | None:
    """Parse ``count`` finite floats from an attribute; None when it is absent.

    Only plain decimal numbers are accepted (what every URDF parser reads alike): no ``_``
    separators, no non-ASCII digits. ``bound`` limits the magnitude when given.
    """
    raw = el.get(attr)
    if raw is None:
        return None
    where = f"{element_label(el)} {attr}"
    parts = raw.split()
    if any(_NON_FINITE.fullmatch(s) for s in parts):
        raise URDFValueError(
            path, where, "is not finite (nan or inf)", "replace it with a finite number"
        )
    if not all(_NUMBER.fullmatch(s) for s in parts):
        raise URDFValueError(path, where, "is not a number", f"write {count} decimal number(s)")
    values = [float(s) for s in parts]
    if len(values) != count:
        raise URDFValueError(
            path,
            where,
            f"has {len(values)} numbers, expected {count}",
            f"write {count} decimal number(s)",
        )
    if not all(math.isfinite(x) for x in values):  # e.g. 1e999
        raise URDFValueError(
            path, where, "is not finite (overflows a double)", "replace it with a finite number"
        )
    if bound is not None and any(abs(x) > bound for x in values):
        raise URDFValueError(
            path, where, f"is larger than {bound:g} in magnitude", "give SI units (m, kg, kg m^2)"
        )
    return values


def _check_numbers(path: object, root: etree._Element) -> None:
    """Every numeric attribute that armdyn reads is present where required and finite."""
    for tag, attr, count, bounded in _NUMERIC:
        for el in root.iter(tag):
            if (tag, attr) in _REQUIRED and el.get(attr) is None:
                parent = el.getparent()
                if tag == "axis" and parent is not None and _tag(parent) != "joint":
                    continue
                raise URDFValueError(
                    path, f"{element_label(el)} {attr}", "is missing", f'add {attr}="..."'
                )
            parse_floats(path, el, attr, count, MAX_MAGNITUDE if bounded else None)
