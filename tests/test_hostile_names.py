"""Hostile but valid names: they reach the manifest unchanged and never the C code.

Link, joint and robot names may hold spaces, quotes, newlines, comment delimiters,
preprocessor lines, backslashes and non-ASCII text. C identifiers come only from NAME, so
the generated C must compile cleanly and contain none of that text.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from armdyn.cli import main as cli_main
from armdyn.derive.codegen import c_identifier, check_name
from armdyn.derive.errors import OptionError
from armdyn.derive.pipeline import derive
from armdyn.derive.reader import load_tree

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
C_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

ROBOT = 'evil "robot" */ #include <stdio.h> /* \\ ünïcødé\nbot'
LINKS = [
    "base link",
    'link "one" */ int x; /*',
    '#include "/etc/passwd"',
    "back\\slash\\n",
    "ünï-cødé 関節",
    "new\nline\ttab",
]
JOINTS = ["joint 1 */", "/* j2", "#define j3 1", 'j4 \\ "q"', "关节五"]
# Text of the names that cannot survive as C identifiers: none may appear in the C.
DISTINCTIVE = [
    '"robot"',
    "*/ #include",
    "#include <stdio",
    "ünïcødé",
    "base link",
    'link "one"',
    "*/ int x",
    '#include "/etc',
    "back\\slash",
    "ünï-cødé",
    "関節",
    "new\nline",
    "line\ttab",
    "joint 1",
    "/* j2",
    "#define j3",
    "j4 \\",
    '\\ "q"',
    "关节五",
    "\\ ü",
]


def _attr(text: str) -> str:
    """An XML attribute value (quoted), newlines and tabs as character references."""
    out = (
        text.replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace('"', "&quot;")
        .replace("\n", "&#10;")
        .replace("\t", "&#9;")
    )
    return f'"{out}"'


def hostile_urdf() -> str:
    """A branched tree of the hostile names: base -> 1 -> (2 -> 3, 4 -> 5)."""
    inertial = (
        '<inertial><origin xyz="0.1 0.02 0" rpy="0 0 0"/><mass value="1.5"/>'
        '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>'
    )
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<robot name={_attr(ROBOT)}>",
        f"  <link name={_attr(LINKS[0])}/>",
    ]
    parents = [0, 1, 2, 1, 4]
    types = ["revolute", "continuous", "prismatic", "revolute", "revolute"]
    axes = ["0 0 1", "0 1 0", "1 0 0", "0.6 0 0.8", "1 1 0"]
    for k, joint in enumerate(JOINTS):
        parts.append(f"  <link name={_attr(LINKS[k + 1])}>{inertial}</link>")
        parts.append(
            f"  <joint name={_attr(joint)} type={_attr(types[k])}>"
            f"<parent link={_attr(LINKS[parents[k]])}/><child link={_attr(LINKS[k + 1])}/>"
            f'<origin xyz="0 0.05 0.2" rpy="0.1 0 0.2"/><axis xyz="{axes[k]}"/>'
            '<limit lower="-1" upper="1" effort="10" velocity="2"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


@pytest.fixture(scope="module")
def hostile(tmp_path_factory) -> tuple[Path, Path]:
    """The hostile URDF and its generated folder (default NAME from the robot's name)."""
    folder = tmp_path_factory.mktemp("hostile")
    urdf = folder / "hostile.urdf"
    urdf.write_text(hostile_urdf(), encoding="utf-8")
    return urdf, derive(urdf, out=folder / "out").folder


def test_tree_keeps_names(hostile):
    tree = load_tree(hostile[0])
    assert tree.name == ROBOT
    assert sorted(tree.joint_names) == sorted(JOINTS)
    assert sorted(b.name for b in tree.bodies) == sorted(LINKS[1:])


def test_generated_c_compiles_strictly(hostile, tmp_path):
    folder = hostile[1]
    cc = shutil.which("gcc") or pytest.skip("gcc not installed")
    src = folder / f"{folder.name}.c"
    proc = subprocess.run(
        [cc, *STRICT, f"-I{folder}", "-c", str(src), "-o", str(tmp_path / "x.o")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_no_urdf_name_in_c(hostile):
    folder = hostile[1]
    for ext in (".c", ".h"):
        text = (folder / f"{folder.name}{ext}").read_text(encoding="utf-8")
        assert text.isascii(), ext
        for piece in DISTINCTIVE:
            assert piece not in text, (ext, piece)
        # Comments hold only the banner and fixed documentation: no comment delimiter inside.
        for comment in re.findall(r"/\*(.*?)\*/", text, flags=re.S):
            assert "/*" not in comment


def test_manifest_keeps_original_names(hostile):
    urdf, folder = hostile
    raw = (folder / "manifest.json").read_text(encoding="utf-8")
    manifest = json.loads(raw)
    assert manifest["robot_name"] == ROBOT
    tree = load_tree(urdf)
    assert [j["name"] for j in manifest["joints"]] == tree.joint_names
    assert sorted(j["name"] for j in manifest["joints"]) == sorted(JOINTS)
    assert sorted(j["link"] for j in manifest["joints"]) == sorted(LINKS[1:])
    assert {n.rsplit(".", 1)[0] for n in manifest["param_names"]} == set(LINKS[1:])
    assert manifest["name"] == folder.name == c_identifier(ROBOT)


@pytest.mark.parametrize(
    "text",
    [
        ROBOT,
        *LINKS,
        *JOINTS,
        "",
        "_",
        "123",
        "int",
        "while",
        "__init__",
        "x" * 500,
        "ü" * 10,
        "a\0b",
        "class",
    ],
)
def test_c_identifier_of_hostile_text_is_valid(text):
    ident = c_identifier(text)
    assert C_IDENT.fullmatch(ident) and ident.isascii() and len(ident) <= 63
    assert check_name(ident) == ident


BAD_NAMES = ["1abc", "a-b", "int", "", "x" * 200, "a b", "ü", "__x", "a;b", "a\nb"]


@pytest.mark.parametrize("name", BAD_NAMES, ids=lambda s: repr(s[:12]))
def test_bad_name_is_an_option_error(name, tmp_path):
    from helpers import ARM3_URDF

    with pytest.raises(OptionError) as info:
        derive(ARM3_URDF, out=tmp_path / "out", name=name)
    assert "--name" in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", BAD_NAMES, ids=lambda s: repr(s[:12]))
def test_bad_name_cli(name, tmp_path, capsys):
    from helpers import ARM3_URDF

    out = tmp_path / "out"
    assert cli_main(["derive", str(ARM3_URDF), "--out", str(out), "--name", name]) != 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("armdyn derive: error: --name=")
    assert not out.exists()


def test_bad_name_cli_process(tmp_path):
    from helpers import ARM3_URDF

    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "armdyn.cli",
            "derive",
            str(ARM3_URDF),
            "--out",
            str(out),
            "--name",
            "a-b",
        ],
        capture_output=True,
        text=True,
        timeout=20,
    )
    assert proc.returncode != 0
    assert proc.stderr.splitlines() == [proc.stderr.strip()] and "Traceback" not in proc.stderr
    assert "--name='a-b'" in proc.stderr
    assert not out.exists()


def test_hostile_file_name_stays_out_of_the_code(tmp_path, monkeypatch):
    """The URDF's (relative) path is the only URDF text in the C: a sanitized comment."""
    from armdyn.derive.pipeline import generate_code

    (tmp_path / "we*").mkdir()
    urdf = Path("we*") / 'ird #include "x" \\ ü\nname.urdf'
    monkeypatch.chdir(tmp_path)
    urdf.write_text(hostile_urdf(), encoding="utf-8")
    code = generate_code(urdf, "hostile")
    for fname in ("hostile.c", "hostile.h"):
        text = code.files[fname]
        assert text.isascii()
        for piece in ("*/ird", '#include "x"', "\\ ", "ü", "\nname"):
            assert piece not in text, (fname, piece)
    assert code.manifest.urdf.path == urdf.as_posix()
