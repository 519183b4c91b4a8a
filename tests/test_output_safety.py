"""Output safety: derive, simulate and study replace only a folder armdyn wrote itself.

Every hostile case is built in a temporary tree; the whole tree (paths, types, sizes,
modes, inodes, sha256 of files, symlink targets) is fingerprinted before and after each
refusal and must be unchanged. The compile cache lives outside the fingerprinted tree.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from armdyn import atomic_write, outputs
from armdyn.cli import main
from armdyn.derive.errors import OutputInTheWayError
from armdyn.derive.manifest import Manifest
from armdyn.derive.pipeline import derive
from armdyn.sim import pool as sim_pool
from armdyn.sim import study as sim_study
from helpers import ARM3_GENERATED, ARM3_URDF


def fingerprint(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (and root itself): type, mode, inode, size, content."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for p in [Path(dirpath), *(Path(dirpath) / n for n in dirnames + filenames)]:
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                content = os.readlink(p)
            elif stat.S_ISREG(st.st_mode):
                content = hashlib.sha256(p.read_bytes()).hexdigest()
            else:
                content = None
            out[p.relative_to(root).as_posix()] = (
                stat.S_IFMT(st.st_mode),
                stat.S_IMODE(st.st_mode),
                st.st_ino,
                st.st_size if content else None,
                content,
            )
    return out


@pytest.fixture
def tree(tmp_path, monkeypatch) -> Path:
    """A temporary tree to build hostile cases in; the cache is beside it, not in it."""
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    root = tmp_path / "tree"
    root.mkdir()
    monkeypatch.chdir(root)  # short relative socket paths, and '.' cases start here
    return root


def _user_folder(path: Path) -> Path:
    (path / "sub").mkdir(parents=True)
    (path / "thesis.tex").write_text("\\documentclass{article}\n")
    (path / "sub" / "notes.txt").write_text("keep\n")
    return path


def _armdyn_generated(path: Path) -> Path:
    shutil.copytree(ARM3_GENERATED, path)
    return path


def _armdyn_simulation(path: Path) -> Path:
    sim_study.write_outputs(path, {"run.npz": b"npz bytes"}, {"runs": []})
    return path


def _legacy(path: Path) -> Path:
    """A generated folder as manifest format 1 wrote it (no signature block)."""
    _armdyn_generated(path)
    doc = json.loads((path / "manifest.json").read_text())
    doc.pop(outputs.MARKER_KEY)
    doc["format"] = 1
    (path / "manifest.json").write_text(json.dumps(doc, indent=2) + "\n")
    return path


def build(case: str, target: Path, armdyn_folder) -> tuple[Path, str]:
    """Put ``case`` at ``target``; returns (target, the word the error must contain)."""
    if case == "regular file":
        shutil.copy(ARM3_URDF, target)
        return target, "regular file"
    if case == "symlink to a user folder":
        target.symlink_to(_user_folder(target.parent / "user"))
        return target, "symbolic link"
    if case == "dangling symlink":
        target.symlink_to(target.parent / "nowhere")
        return target, "symbolic link"
    if case == "fifo":
        os.mkfifo(target)
        return target, "FIFO"
    if case == "socket":
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.bind(os.path.relpath(target))
        sock.close()
        return target, "socket"
    if case == "foreign folder":
        return _user_folder(target), "did not write"
    if case == "armdyn folder with an extra file":
        (armdyn_folder(target) / "my_controller.c").write_text("int main(void) { return 0; }\n")
        return target, "my_controller.c"
    if case == "armdyn folder with a listed name as a folder":
        folder = armdyn_folder(target)
        listed = sorted(
            json.loads(next(folder.glob("*.json")).read_text())[outputs.MARKER_KEY]["files"]
        )[0]
        (folder / listed).unlink()
        (folder / listed).mkdir()
        return target, listed
    if case == "parent is a file":
        shutil.copy(ARM3_URDF, target.parent / "robot.urdf")
        return target.parent / "robot.urdf" / target.name, "robot.urdf is a regular file"
    raise AssertionError(case)


CASES = [
    "regular file",
    "symlink to a user folder",
    "dangling symlink",
    "fifo",
    "socket",
    "foreign folder",
    "armdyn folder with an extra file",
    "armdyn folder with a listed name as a folder",
    "parent is a file",
]


def refused(capsys, argv: list[str], root: Path, path: str, word: str) -> None:
    """``armdyn argv`` exits 2 with one stderr line naming ``path``; ``root`` unchanged."""
    before = fingerprint(root)
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"armdyn {argv[0]}: error: {path}: "), lines[0]
    assert word in lines[0] and "nothing was changed" in lines[0], lines[0]
    assert captured.out == ""
    assert fingerprint(root) == before


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if any simulation starts."""

    def forbidden(*args, **kwargs):
        raise AssertionError("a simulation ran before the output was checked")

    monkeypatch.setattr(sim_study, "run_study", forbidden)
    monkeypatch.setattr(sim_pool, "run_c", forbidden)  # where runs call the C loop


@pytest.mark.parametrize("case", CASES)
def test_derive_refuses(case, tree, capsys):
    (tree / "gen").mkdir()
    target, word = build(case, tree / "gen" / "arm3", _armdyn_generated)
    refused(
        capsys,
        ["derive", str(ARM3_URDF), "--out", str(target.parent), "--name", "arm3"],
        tree,
        str(target),
        word,
    )


@pytest.mark.parametrize("case", CASES)
def test_simulate_refuses(case, tree, capsys, no_simulation):
    target, word = build(case, tree / "out", _armdyn_simulation)
    refused(
        capsys,
        ["simulate", "--scenario", "paper-cos", "--no-figures", "--out", str(target)],
        tree,
        str(target),
        word,
    )


@pytest.mark.parametrize("case", CASES)
def test_study_refuses(case, tree, capsys, no_simulation):
    target, word = build(case, tree / "out", _armdyn_simulation)
    refused(capsys, ["study", "--out", str(target)], tree, str(target), word)


def test_study_refuses_a_foreign_folder_for_real(tree, capsys):
    """Nothing patched: the real study refuses before deriving, verifying or simulating."""
    target = _user_folder(tree / "out")
    refused(capsys, ["study", "--out", str(target)], tree, str(target), "did not write")


@pytest.mark.parametrize("command", ["simulate", "study"])
@pytest.mark.parametrize("out", [".", "..", "./", "sub/.."])
def test_working_folder_and_its_ancestors_are_refused(
    command, out, tree, capsys, monkeypatch, no_simulation
):
    work = _armdyn_simulation(tree / "work")  # armdyn's own folder, but the working one
    if out == "sub/..":
        (work / "sub").mkdir()
    monkeypatch.chdir(work)
    path = str(Path(out))
    argv = [command, "--out", out] + (["--scenario", "paper-cos"] if command == "simulate" else [])
    refused(capsys, argv, tree, path, "working folder")


def test_derive_into_the_working_folder_is_refused(tree, capsys):
    work = _armdyn_generated(tree / "arm3")
    os.chdir(work)
    refused(
        capsys,
        ["derive", str(ARM3_URDF), "--out", "..", "--name", "arm3"],
        tree,
        "../arm3",
        "working folder",
    )


def test_legacy_folder_with_an_extra_file_is_refused(tree, capsys):
    target = _legacy(tree / "gen" / "arm3")
    (target / "my_controller.c").write_text("/* mine */\n")
    refused(
        capsys,
        ["derive", str(ARM3_URDF), "--out", str(target.parent), "--name", "arm3"],
        tree,
        str(target),
        "did not write",
    )


def test_refusal_names_only_the_first_extra_files(tree):
    target = _armdyn_simulation(tree / "out")
    for k in range(5):
        (target / f"extra{k}.txt").write_text("x")
    with pytest.raises(OutputInTheWayError) as info:
        outputs.ensure_replaceable(target, sim_study.METRICS)
    assert info.value.extra == tuple(f"extra{k}.txt" for k in range(5))
    assert "extra0.txt, extra1.txt, extra2.txt and 2 more" in str(info.value)


def test_special_file_types_are_named():
    assert outputs._type_name(stat.S_IFCHR) == "a character device"
    assert outputs._type_name(stat.S_IFBLK) == "a block device"


def test_refusal_through_a_subprocess(tree):
    os.mkfifo(tree / "pipe")
    (tree / "gen").mkdir()
    os.mkfifo(tree / "gen" / "arm3")
    before = fingerprint(tree)
    for argv, path in (
        (["derive", str(ARM3_URDF), "--out", "gen"], "gen/arm3"),  # NAME from the URDF
        (["simulate", "--scenario", "paper-cos", "--no-figures", "--out", "pipe"], "pipe"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "armdyn.cli", *argv],
            cwd=tree,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.splitlines()
        assert len(lines) == 1 and f"error: {path}: is a FIFO" in lines[0], proc.stderr
        assert fingerprint(tree) == before


# ------------------------------------------------------------------ what is still replaced


def hidden_or_locks(folder: Path) -> list[str]:
    return sorted(
        p.name for p in folder.iterdir() if p.name.startswith(".") or p.name.endswith(".lock")
    )


def test_derive_replaces_its_own_folder_and_leaves_nothing_beside_it(tree, tmp_path):
    manifest = derive(ARM3_URDF, out=tree / "gen", name="arm3")
    assert isinstance(manifest, Manifest) and manifest.folder == tree / "gen" / "arm3"
    again = derive(ARM3_URDF, out=tree / "gen", name="arm3")
    assert again == manifest
    assert sorted(p.name for p in (tree / "gen").iterdir()) == ["arm3"]
    assert sorted(p.name for p in (tree / "gen" / "arm3").iterdir()) == [
        "arm3.c",
        "arm3.h",
        "manifest.json",
        "source.urdf",
    ]
    locks = list((tmp_path / "cache" / "locks").iterdir())
    assert [p.name for p in locks] == [outputs.lock_path(tree / "gen" / "arm3").name]


def test_derive_replaces_a_legacy_folder_once(tree):
    target = _legacy(tree / "gen" / "arm3")
    derive(ARM3_URDF, out=tree / "gen", name="arm3")
    assert Manifest.read(target).files.keys() == {"arm3.c", "arm3.h", "source.urdf"}
    assert hidden_or_locks(tree / "gen") == []


def test_simulate_twice_into_the_same_folder(tree, capsys):
    argv = ["simulate", "--scenario", "paper-cos", "--no-figures", "--out", "out"]
    assert main(argv) == 0
    first = {p.name: p.read_bytes() for p in (tree / "out").iterdir()}
    assert main(argv) == 0, capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (tree / "out").iterdir()} == first
    assert sorted(os.listdir(tree)) == ["out"]
    doc = json.loads(first["metrics.json"])
    listed = doc[outputs.MARKER_KEY]["files"]
    assert listed == {
        n: hashlib.sha256(b).hexdigest() for n, b in first.items() if n != "metrics.json"
    }
    assert doc[outputs.MARKER_KEY]["kind"] == "simulation"


def test_a_folder_appearing_during_the_work_is_refused_at_the_swap(tree):
    """The check under the lock sees what appeared after the first check."""
    target = tree / "out"

    def plant(_tmp):
        _user_folder(target)

    files = sim_study.output_files({"run.npz": b"x"}, {"runs": []})
    with pytest.raises(OutputInTheWayError, match="did not write"):
        atomic_write.write_folder(target, files, check=plant, marker=sim_study.METRICS)
    assert sorted(os.listdir(target)) == ["sub", "thesis.tex"]
    assert os.listdir(tree) == ["out"]  # the temporary folder is gone


def test_write_folder_wants_a_marker_listing_every_file(tree):
    files = sim_study.output_files({"run.npz": b"x"}, {"runs": []})
    with pytest.raises(ValueError, match="does not list"):
        atomic_write.write_folder(tree / "out", {**files, "stray.txt": "x"}, marker="metrics.json")
    with pytest.raises(ValueError, match="missing or not JSON"):
        atomic_write.write_folder(tree / "out", {"a.txt": "x"}, marker="metrics.json")
    assert os.listdir(tree) == []


# ------------------------------------------------------------------ empty folders, changed
# files, markers of another kind, another robot


@pytest.mark.parametrize("marker", sorted(outputs.MARKER_KINDS))
def test_an_empty_folder_is_a_valid_output(marker, tree):
    (tree / "empty").mkdir()
    outputs.ensure_replaceable(tree / "empty", marker)  # nothing can be lost: no refusal


def test_derive_into_an_empty_folder(tree):
    (tree / "gen" / "arm3").mkdir(parents=True)
    assert derive(ARM3_URDF, out=tree / "gen", name="arm3").folder == tree / "gen" / "arm3"
    assert Manifest.read(tree / "gen" / "arm3").name == "arm3"


def _armdyn_identification(path: Path) -> Path:
    files = {"report.md": "# Identification\n", "identified.urdf": ARM3_URDF.read_bytes()}
    files["estimates.json"] = (
        json.dumps({outputs.MARKER_KEY: outputs.output_marker("identification", files)}) + "\n"
    )
    return atomic_write.write_folder(path, files, marker="estimates.json")


KINDS = {
    "generated": (_armdyn_generated, "manifest.json", "arm3.c"),
    "simulation": (_armdyn_simulation, sim_study.METRICS, "run.npz"),
    "identification": (_armdyn_identification, "estimates.json", "report.md"),
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_changed_file_is_the_users(kind, tree):
    make, marker, name = KINDS[kind]
    target = make(tree / "out")
    with (target / name).open("ab") as fh:
        fh.write(b"\n% my edit\n")
    before = fingerprint(tree)
    with pytest.raises(OutputInTheWayError) as info:
        outputs.ensure_replaceable(target, marker)
    assert info.value.changed == (name,) and f"whose {name} changed" in str(info.value)
    assert "--force" in str(info.value) and "nothing was changed" in str(info.value)
    assert fingerprint(tree) == before
    outputs.ensure_replaceable(target, marker, force=True)  # those who mean it


def test_derive_refuses_an_edited_folder_and_force_replaces_it(tree, capsys):
    target = _armdyn_generated(tree / "gen" / "arm3")
    (target / "arm3.c").write_text((target / "arm3.c").read_text() + "/* tuned by hand */\n")
    argv = ["derive", str(ARM3_URDF), "--out", str(target.parent), "--name", "arm3"]
    refused(capsys, argv, tree, str(target), "arm3.c changed")
    assert main([*argv, "--force"]) == 0
    assert "tuned by hand" not in (target / "arm3.c").read_text()
    outputs.ensure_replaceable(target, "manifest.json")  # armdyn's own, unchanged, again


def test_simulate_refuses_an_edited_run_before_running(tree, capsys, no_simulation):
    target = _armdyn_simulation(tree / "out")
    (target / "run.npz").write_bytes(b"my analysis")
    refused(
        capsys,
        ["simulate", "--scenario", "paper-cos", "--no-figures", "--out", str(target)],
        tree,
        str(target),
        "run.npz changed",
    )


@pytest.mark.parametrize(
    "field, value",
    [("signature", "other-tool"), ("kind", "excitation"), ("format", 99)],
    ids=["signature", "kind", "format"],
)
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_marker_block_of_another_signature_kind_or_format_is_foreign(kind, field, value, tree):
    make, marker, _ = KINDS[kind]
    target = make(tree / "out")
    doc = json.loads((target / marker).read_text())
    doc[outputs.MARKER_KEY][field] = value
    (target / marker).write_text(json.dumps(doc))
    before = fingerprint(tree)
    with pytest.raises(OutputInTheWayError, match=f"no {marker} with armdyn's signature"):
        outputs.ensure_replaceable(target, marker)
    assert fingerprint(tree) == before


def test_derive_refuses_another_robot_of_the_same_name(tree, capsys):
    """pybullet's r2d2 and cartpole are both ``<robot name="physics">``: the same folder."""
    two = ARM3_URDF.read_text().replace('<robot name="arm3">', '<robot name="physics">')
    first, second = tree / "r2d2.urdf", tree / "cartpole.urdf"
    first.write_text(two)
    second.write_text(
        two.replace('name="joint3"', 'name="slider"').replace('joint="joint3"', 'joint="slider"')
    )
    assert main(["derive", str(first), "--out", "gen"]) == 0
    capsys.readouterr()
    refused(
        capsys, ["derive", str(second), "--out", "gen"], tree, "gen/physics", "holds another robot"
    )
    assert main(["derive", str(second), "--out", "gen", "--name", "cartpole"]) == 0
    assert main(["derive", str(second), "--out", "gen", "--force"]) == 0
    assert Manifest.read(tree / "gen" / "physics").joint_names[-1] == "slider"


def test_derive_replaces_the_same_robot_edited_or_moved(tree):
    urdf = tree / "arm.urdf"
    urdf.write_text(ARM3_URDF.read_text())
    derive(urdf, out=tree / "gen", name="arm")
    urdf.write_text(
        ARM3_URDF.read_text()
        .replace('name="joint3"', 'name="elbow"')
        .replace('joint="joint3"', 'joint="elbow"')
    )  # same file, a joint renamed
    assert derive(urdf, out=tree / "gen", name="arm").joint_names[-1] == "elbow"
    (tree / "moved").mkdir()
    moved = tree / "moved" / "copy.urdf"
    moved.write_text(urdf.read_text())  # another file, the same robot and joints
    assert derive(moved, out=tree / "gen", name="arm").urdf.path == "copy.urdf"
