"""Checks a URDF's raw XML before any URDF parser sees it.

Hostile files are stopped here: too large, empty, not XML, DTDs and entities (XXE,
entity-expansion bombs), wrong root, missing or malformed numbers. Every error names the
file and the element. Nothing of the file's content beyond element names is echoed.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from lxml import etree

from .errors import URDFStructureError, URDFSyntaxError, URDFValueError

MAX_URDF_BYTES = 16 * 1024 * 1024
"""Largest URDF accepted (16 MiB); real robot descriptions are far smaller."""

_MAX_NAME_ECHO = 60


def read_urdf_xml(path: str | os.PathLike) -> tuple[bytes, etree._Element]:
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
        raise URDFSyntaxError(path, "file", "does not exist or is not a file",
                              "give the path of a .urdf file")
    size = p.stat().st_size
    if size > MAX_URDF_BYTES:
        raise URDFSyntaxError(path, "file", f"is {size} bytes, more than {MAX_URDF_BYTES}",
                              "a URDF this large is not supported; strip embedded data")
    try:
        data = p.read_bytes()
    except OSError as err:
        raise URDFSyntaxError(path, "file", f"cannot be read ({err.strerror})",
                              "check its permissions") from err
    if not data.strip():
        raise URDFSyntaxError(path, "file", "is empty", "give a URDF with a <robot> element")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=False, remove_comments=True, dtd_validation=False)
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as err:
        line = getattr(err, "lineno", None) or getattr(err, "position", (None,))[0]
        raise URDFSyntaxError(path, f"line {line}", "is not well-formed XML",
                              "fix the XML (truncated file or stray character?)") from err
    docinfo = root.getroottree().docinfo
    if docinfo.internalDTD is not None or docinfo.doctype:
        raise URDFSyntaxError(path, "<!DOCTYPE>", "DTDs and entities are not allowed",
                              "remove the DOCTYPE and expand any entities (run xacro first)")
    if any(isinstance(el, etree._Entity) for el in root.iter()):
        raise URDFSyntaxError(path, "entity reference", "entities are not allowed",
                              "expand the entities")
    if not isinstance(root.tag, str) or etree.QName(root).localname != "robot":
        raise URDFStructureError(path, f"<{_tag(root)}>", "the root element is not <robot>",
                                 "a URDF's root element must be <robot name=...>")
    _check_numbers(path, root)
    return data, root


def element_label(el: etree._Element) -> str:
    """A short label for an element: ``joint 'elbow' <axis>``, quoting at most 60 chars."""
    owner = el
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


# Attributes that must hold numbers: (element tag, attribute, count, parent tags or None).
_NUMERIC = (
    ("origin", "xyz", 3), ("origin", "rpy", 3), ("axis", "xyz", 3),
    ("mass", "value", 1),
    ("inertia", "ixx", 1), ("inertia", "ixy", 1), ("inertia", "ixz", 1),
    ("inertia", "iyy", 1), ("inertia", "iyz", 1), ("inertia", "izz", 1),
    ("limit", "lower", 1), ("limit", "upper", 1), ("limit", "effort", 1),
    ("limit", "velocity", 1),
    ("mimic", "multiplier", 1), ("mimic", "offset", 1),
)
_REQUIRED = {("mass", "value"), ("axis", "xyz")} | {
    ("inertia", k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}


def parse_floats(path: object, el: etree._Element, attr: str, count: int) -> list[float] | None:
    """Parse ``count`` finite floats from an attribute; None when it is absent."""
    raw = el.get(attr)
    if raw is None:
        return None
    where = f"{element_label(el)} {attr}"
    parts = raw.split()
    try:
        values = [float(s) for s in parts]
    except ValueError as err:
        raise URDFValueError(path, where, "is not a number",
                             f"write {count} decimal number(s)") from err
    if len(values) != count:
        raise URDFValueError(path, where, f"has {len(values)} numbers, expected {count}",
                             f"write {count} decimal number(s)")
    if not all(math.isfinite(x) for x in values):
        raise URDFValueError(path, where, "is not finite (nan or inf)",
                             "replace it with a finite number")
    return values


def _check_numbers(path: object, root: etree._Element) -> None:
    """Every numeric attribute that armdyn reads is present where required and finite."""
    for tag, attr, count in _NUMERIC:
        for el in root.iter(tag):
            if (tag, attr) in _REQUIRED and el.get(attr) is None:
                if tag == "axis" and el.getparent() is not None and _tag(el.getparent()) != "joint":
                    continue
                raise URDFValueError(path, f"{element_label(el)} {attr}", "is missing",
                                     f"add {attr}=\"...\"")
            parse_floats(path, el, attr, count)
