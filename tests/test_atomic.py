"""Atomic output: an interrupted or failing derive leaves the previous folder intact.

The compile check is made slow with a compiler wrapper (``$CC``) that waits before running
gcc, so that signals arrive while a derive is half done (its temporary folder written, the
target not yet replaced). Every subprocess uses a fresh ``$ARMDYN_CACHE`` so that the
compiler really runs.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from armdyn import atomic_write, outputs
from armdyn.derive.errors import CompilerError, OutputWriteError
from armdyn.derive.pipeline import SOURCE_URDF, derive, generate_code
from helpers import ARM3_URDF

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def leftovers(parent: Path, name: str) -> list[str]:
    """Hidden entries next to the target (temporary and old folders, lock files): none."""
    return sorted(
        p.name for p in parent.iterdir() if p.name.startswith(".") or p.name.endswith(".lock")
    )


@pytest.fixture
def previous(tmp_path) -> tuple[Path, dict[str, bytes]]:
    """A folder holding a previous good output ``out/arm3`` and its bytes."""
    target = derive(ARM3_URDF, out=tmp_path / "out", name="arm3").folder
    return target, snapshot(target)


def slow_cc(folder: Path, marker: Path, delay: float | None) -> Path:
    """A compiler wrapper: touches ``marker``, waits ``delay`` s, then runs gcc.

    With ``delay=None`` it just waits (``exec sleep``: killing it leaves no orphan).
    """
    folder.mkdir(exist_ok=True)
    script = folder / "slowcc"
    tail = "exec sleep 60\n" if delay is None else f'sleep {delay}\nexec gcc "$@"\n'
    script.write_text(f'#!/bin/sh\ntouch "{marker}"\n{tail}')
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return script


def start_derive(urdf: Path, out: Path, name: str, cc: Path | str, cache: Path) -> subprocess.Popen:
    env = {**os.environ, "CC": str(cc), "ARMDYN_CACHE": str(cache)}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "armdyn.cli",
            "derive",
            str(urdf),
            "--out",
            str(out),
            "--name",
            name,
        ],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the derive never reached its compile check"
        time.sleep(0.02)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_compile_keeps_previous_output(sig, previous, tmp_path):
    target, before = previous
    other = tmp_path / "other.urdf"  # a different robot: a completed derive would change bytes
    other.write_text(ARM3_URDF.read_text().replace('value="15.0"', 'value="12.0"'))
    marker = tmp_path / "compiling"
    proc = start_derive(
        other, target.parent, "arm3", slow_cc(tmp_path, marker, None), tmp_path / "cache"
    )
    wait_for(marker, proc)
    assert any(p.name.startswith(".arm3.tmp-") for p in target.parent.iterdir())
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=20)
    assert "Traceback" not in err and len(err.splitlines()) <= 1, err
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "interrupted" in err
    else:
        assert proc.returncode == 128 + signal.SIGTERM
    assert snapshot(target) == before
    assert leftovers(target.parent, "arm3") == []


def test_compiler_failure_keeps_previous_output(previous, tmp_path, monkeypatch):
    target, before = previous
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    with pytest.raises(CompilerError):
        derive(ARM3_URDF, out=target.parent, name="arm3")
    assert snapshot(target) == before
    assert leftovers(target.parent, "arm3") == []


def test_compiler_failure_cli(previous, tmp_path):
    target, before = previous
    env = {**os.environ, "CC": "false", "ARMDYN_CACHE": str(tmp_path / "cache")}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "armdyn.cli",
            "derive",
            str(ARM3_URDF),
            "--out",
            str(target.parent),
            "--name",
            "arm3",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr
    assert snapshot(target) == before
    assert leftovers(target.parent, "arm3") == []


@pytest.mark.parametrize("fail_at", ["write", "check", "rename"])
def test_interrupt_at_each_step_keeps_previous_output(fail_at, previous, monkeypatch):
    """KeyboardInterrupt while writing files, while checking, between the two renames."""
    target, before = previous
    files = {"arm3.c": "int x;\n", "arm3.h": "\n"}
    files["manifest.json"] = json.dumps(
        {outputs.MARKER_KEY: outputs.output_marker("generated", files)}
    )
    check = None
    if fail_at == "write":
        real_write, written = Path.write_bytes, []

        def write_bytes(path, data):
            written.append(path)
            if len(written) == 2:  # one file written, the second one fails
                raise TypeError("boom")
            return real_write(path, data)

        monkeypatch.setattr(Path, "write_bytes", write_bytes)

        def check(_tmp):
            raise AssertionError("not reached")
    elif fail_at == "check":

        def check(_tmp):
            raise KeyboardInterrupt
    else:
        real_rename, calls = os.rename, []

        def rename(src, dst):
            calls.append(dst)
            if len(calls) == 2:  # target moved aside, new folder not yet in place
                raise KeyboardInterrupt
            real_rename(src, dst)

        monkeypatch.setattr(atomic_write.os, "rename", rename)
    with pytest.raises((KeyboardInterrupt, TypeError)):
        atomic_write.write_folder(target, files, check=check, marker="manifest.json")
    monkeypatch.undo()
    assert snapshot(target) == before
    assert leftovers(target.parent, "arm3") == []


def _consistent(folder: Path) -> str:
    """Check that a generated folder's files belong together; return the URDF's hash."""
    name = folder.name
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [f"{name}.c", f"{name}.h", "manifest.json", SOURCE_URDF]
    )
    manifest = json.loads((folder / "manifest.json").read_text())
    sha = hashlib.sha256((folder / SOURCE_URDF).read_bytes()).hexdigest()
    assert manifest["urdf"]["sha256"] == sha and manifest["name"] == name
    for ext in (".c", ".h"):
        assert f"Input URDF sha256: {sha}" in (folder / f"{name}{ext}").read_text()
    return sha


@pytest.mark.slow
def test_two_derives_at_once_take_turns(tmp_path):
    """Two derives of the same robot into one folder: the second holds off until the first
    has swapped its folder in (the target is held from the check to the rename), then
    replaces it; neither sees the other's half-done work."""
    a = tmp_path / "a.urdf"
    b = tmp_path / "b.urdf"
    text = ARM3_URDF.read_text()
    a.write_text(text)
    b.write_text(text.replace('value="5.0"', 'value="6.0"'))
    out = tmp_path / "out"
    out.mkdir()
    markers = [tmp_path / "ma", tmp_path / "mb"]
    cache = tmp_path / "cache"
    procs = [
        start_derive(urdf, out, "robot", slow_cc(tmp_path / f"cc{k}", marker, 1.0), cache)
        for k, (urdf, marker) in enumerate(zip((a, b), markers, strict=True))
    ]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    starts = sorted(m.stat().st_mtime for m in markers)
    assert starts[1] - starts[0] >= 0.9  # the compiles (1 s each) did not overlap
    sha = _consistent(out / "robot")
    winner = a if sha == hashlib.sha256(a.read_bytes()).hexdigest() else b
    expected = generate_code(winner, "robot").files
    got = snapshot(out / "robot")
    assert got == {k: v if isinstance(v, bytes) else v.encode() for k, v in expected.items()}
    assert leftovers(out, "robot") == []


@pytest.mark.slow
def test_two_derives_of_different_robots_at_once_one_is_refused(tmp_path):
    """Two robots, one ``--out``/``--name``, started together: one writes its folder, the
    other is refused in one line once it sees the first's robot (before, both exited 0
    and the folder silently held whichever finished last)."""
    a, b = tmp_path / "a.urdf", tmp_path / "b.urdf"
    text = ARM3_URDF.read_text()
    a.write_text(text)
    b.write_text(text.replace('<robot name="arm3">', '<robot name="other_arm">'))
    out = tmp_path / "out"
    markers = [tmp_path / "ma", tmp_path / "mb"]
    procs = [
        start_derive(
            urdf, out, "robot", slow_cc(tmp_path / f"cc{k}", marker, 1.0), tmp_path / "cache"
        )
        for k, (urdf, marker) in enumerate(zip((a, b), markers, strict=True))
    ]
    results = [(p.returncode, err) for p in procs for _, err in [p.communicate(timeout=120)]]
    assert sorted(code for code, _ in results) == [0, 2], results
    loser = next(err for code, err in results if code == 2).splitlines()
    assert len(loser) == 1 and "holds another robot" in loser[0] and "--name" in loser[0]
    winner = (a, b)[[code for code, _ in results].index(0)]
    assert _consistent(out / "robot") == hashlib.sha256(winner.read_bytes()).hexdigest()
    assert leftovers(out, "robot") == []


def test_signal_in_a_critical_step_is_deferred():
    reached = []
    with pytest.raises(KeyboardInterrupt), atomic_write._signals_deferred() as pending:
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 2
        while not pending() and time.monotonic() < deadline:
            time.sleep(0.001)
        assert pending()
        reached.append(True)
    assert reached


def test_stale_old_folder_of_a_killed_writer_is_removed(previous):
    target, before = previous
    stale = target.parent / ".arm3.old-killed"
    (stale / "x").mkdir(parents=True)
    derive(ARM3_URDF, out=target.parent, name="arm3")
    assert snapshot(target) == before
    assert leftovers(target.parent, "arm3") == []


def test_lock_file_symlink_is_not_followed(previous, tmp_path, monkeypatch):
    target, _ = previous
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    lock = outputs.lock_path(target)
    assert lock.is_relative_to(tmp_path / "cache" / "locks")
    lock.parent.mkdir(parents=True, exist_ok=True)
    lock.symlink_to(victim)
    with pytest.raises(OutputWriteError, match="cannot be written"):
        derive(ARM3_URDF, out=target.parent, name="arm3")
    assert victim.read_text() == "keep me"


def test_unwritable_output_is_one_line(tmp_path, capsys):
    from armdyn.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["derive", str(ARM3_URDF), "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "cannot be created" in err[0] and "regular file" in err[0], err
    assert blocker.read_text() == "not a folder"


def test_interrupted_compile_leaves_no_temp_library_in_cache(tmp_path):
    marker, cache = tmp_path / "compiling", tmp_path / "cache"
    proc = start_derive(ARM3_URDF, tmp_path / "out", "arm3", slow_cc(tmp_path, marker, None), cache)
    wait_for(marker, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=20)
    assert list(cache.rglob("tmp*.so")) == []
