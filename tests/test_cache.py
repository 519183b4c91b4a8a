"""derive.cache: every damaged entry is rebuilt before it is opened, or one clear error.

Faults are injected into a copy of a cache holding arm3's library and a neighbour entry
(another robot, arm3 with a longer link, built under the same library name). Loads that
would have crashed (a truncated ELF makes ``dlopen`` raise SIGBUS) run in a subprocess, so
a regression fails a test instead of killing the run. Each test checks the outcome (the
values against Pinocchio, or the error) and that nothing else in the cache changed.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armdyn.derive import cache_build, fastcall
from armdyn.derive.errors import CompilerError, GeneratedCodeError
from armdyn.derive.library import compile_library
from armdyn.derive.reference import pinocchio_reference
from helpers import ARM3_GENERATED, ARM3_URDF

LIB = "libarm3.so"
_CHILD = """
import json, sys
import numpy as np
from armdyn.derive import load
model = load(sys.argv[1])
q, dq, a = np.array([0.3, -0.8, 1.1]), np.array([0.5, 0.2, -0.4]), np.array([1.0, -2.0, 0.5])
print(json.dumps({"G": model.gravity(q).tolist(), "M": model.mass_matrix(q).tolist(),
                  "tau": model.torque(q, dq, dq, a).tolist()}))
"""
_FAKE_CC = """#!/bin/sh
echo "$*" >> "{log}"
sleep "${{ARMDYN_TEST_CC_SLEEP:-0}}"
if [ -n "$ARMDYN_TEST_CC_FAIL" ]; then
  prev=""
  for arg in "$@"; do
    if [ "$prev" = "-o" ]; then printf 'half an object' > "$arg"; fi
    prev="$arg"
  done
  echo "cc1: fatal error: error writing to output: No space left on device" >&2
  exit 1
fi
exec cc "$@"
"""


def _fake_cc(folder: Path) -> tuple[Path, Path]:
    """A compiler wrapper that logs each call (and fails on request); returns (cc, log)."""
    log = folder / "cc.log"
    script = folder / "fake-cc"
    script.write_text(_FAKE_CC.format(log=log))
    script.chmod(0o755)
    return script, log


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """A cache with arm3's library and a longer arm3's (same library name), built once."""
    root = tmp_path_factory.mktemp("pristine")
    other_urdf = root / "arm3.urdf"  # link1 1.5 m instead of 1 m: other numbers in the C
    text = ARM3_URDF.read_text()
    other_urdf.write_text(
        text.replace(
            '<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="1.5 0 0" rpy="0 0 0"/>', 1
        )
    )
    assert other_urdf.read_text() != text
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ARMDYN_CACHE", str(root / "cache"))
        from armdyn.derive import derive

        derive(other_urdf, out=root / "other", name="arm3")
        other = compile_library(root / "other" / "arm3")
        lib = compile_library(ARM3_GENERATED)
        fastcall.extension_path()  # what every load also builds (the Python call path)
    assert other.parent != lib.parent and other.name == lib.name == LIB
    assert other.read_bytes() != lib.read_bytes()
    return root / "cache", lib.relative_to(root / "cache"), other.relative_to(root / "cache")


@pytest.fixture(scope="module")
def expected():
    """G, M and τ of arm3 at the child's state, by Pinocchio."""
    ref = pinocchio_reference(ARM3_URDF)
    q, dq, a = np.array([0.3, -0.8, 1.1]), np.array([0.5, 0.2, -0.4]), np.array([1.0, -2.0, 0.5])
    return {"G": ref.gravity(q), "M": ref.mass_matrix(q), "tau": ref.rnea(q, dq, a)}


@pytest.fixture
def fresh(pristine, tmp_path, monkeypatch):
    """A private copy of the pristine cache: (cache folder, arm3's library, the other one)."""
    root, lib, other = pristine
    copy = tmp_path / "cache"
    shutil.copytree(root, copy, symlinks=True)
    monkeypatch.setenv("ARMDYN_CACHE", str(copy))
    return copy, copy / lib, copy / other


def _snapshot(root: Path, skip: Path | None = None) -> dict[str, tuple]:
    """Every path under root (not following links) -> (mode, size, sha256, mtime)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if skip is not None and path.is_relative_to(skip):
            continue
        st = path.lstat()
        sha = (
            hashlib.sha256(path.read_bytes()).hexdigest()
            if path.is_file() and not path.is_symlink()
            else None
        )
        out[str(path.relative_to(root))] = (st.st_mode, st.st_size, sha, st.st_mtime_ns)
    return out


def _load_in_child(
    env_cache: Path, folder: Path = ARM3_GENERATED, extra_env: dict | None = None
) -> subprocess.CompletedProcess:
    env = {**os.environ, "ARMDYN_CACHE": str(env_cache), **(extra_env or {})}
    return subprocess.run(
        [sys.executable, "-c", _CHILD, str(folder)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _assert_correct(stdout: str, expected) -> None:
    got = json.loads(stdout)
    for key, ref in expected.items():
        np.testing.assert_allclose(np.array(got[key]), ref, rtol=0, atol=1e-10)


def _assert_entry_clean(lib: Path) -> None:
    """The entry holds the library, its record and the lock file, and they agree."""
    assert sorted(p.name for p in lib.parent.iterdir()) == sorted(
        [LIB, LIB + ".json", f".{LIB}.lock"]
    )
    record = json.loads((lib.parent / (LIB + ".json")).read_text())
    assert record["size"] == lib.stat().st_size
    assert record["sha256"] == hashlib.sha256(lib.read_bytes()).hexdigest()
    assert record["key"] == lib.parent.name and record["file"] == LIB


def _truncate(lib, other, rng):  # an interrupted copy: the first 1000 bytes
    lib.write_bytes(lib.read_bytes()[:1000])


def _empty(lib, other, rng):
    lib.write_bytes(b"")


def _random_bytes(lib, other, rng):
    lib.write_bytes(rng.bytes(lib.stat().st_size))


def _one_byte(lib, other, rng):  # a bad sync: same size, one byte differs
    data = bytearray(lib.read_bytes())
    data[len(data) // 2] ^= 0xFF
    lib.write_bytes(bytes(data))


def _foreign(lib, other, rng):  # another robot's library under this name
    shutil.copyfile(other, lib)


def _foreign_with_record(lib, other, rng):  # ... and its build record too
    shutil.copyfile(other, lib)
    shutil.copyfile(other.parent / (LIB + ".json"), lib.parent / (LIB + ".json"))


def _symlink(lib, other, rng):
    lib.unlink()
    lib.symlink_to(other)


def _directory(lib, other, rng):
    lib.unlink()
    lib.mkdir()
    (lib / "junk").write_text("x")


def _no_record(lib, other, rng):
    (lib.parent / (LIB + ".json")).unlink()


def _bad_record(lib, other, rng):
    (lib.parent / (LIB + ".json")).write_text('{"size": ')


def _no_library(lib, other, rng):
    lib.unlink()


def _entry_is_a_file(lib, other, rng):
    shutil.rmtree(lib.parent)
    lib.parent.write_bytes(b"not a folder")


FAULTS = {
    f.__name__.lstrip("_"): f
    for f in (
        _truncate,
        _empty,
        _random_bytes,
        _one_byte,
        _foreign,
        _foreign_with_record,
        _symlink,
        _directory,
        _no_record,
        _bad_record,
        _no_library,
        _entry_is_a_file,
    )
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_damaged_entry_is_rebuilt_with_one_warning(fault, fresh, expected, rng):
    root, lib, other = fresh
    FAULTS[fault](lib, other, rng)
    before = _snapshot(root, skip=lib.parent)
    result = _load_in_child(root)
    assert result.returncode == 0, result.stderr  # never a signal (-7 for SIGBUS)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("armdyn: warning: "), result.stderr
    assert str(lib if fault != "entry_is_a_file" else lib.parent) in lines[0]
    _assert_correct(result.stdout, expected)
    _assert_entry_clean(lib)
    assert _snapshot(root, skip=lib.parent) == before  # nothing else was touched


def test_an_intact_entry_is_used_silently_and_untouched(fresh, expected):
    root, lib, _ = fresh
    before = _snapshot(root)
    result = _load_in_child(root)
    assert result.returncode == 0 and result.stderr == ""
    _assert_correct(result.stdout, expected)
    assert _snapshot(root) == before  # the fast path takes no lock and writes nothing
    _assert_entry_clean(lib)


def test_the_check_happens_before_dlopen(fresh):
    """Without the check the truncated library kills the process: the hazard is real."""
    _, lib, _ = fresh
    _truncate(lib, None, None)
    code = f"import ctypes; ctypes.CDLL({str(lib)!r})"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert result.returncode != 0  # SIGBUS (-7) on glibc, or at least a failed dlopen


def test_a_compile_failing_half_way_leaves_nothing(fresh, tmp_path, monkeypatch):
    root, _, _ = fresh
    cc, log = _fake_cc(tmp_path)
    monkeypatch.setenv("CC", str(cc))
    lib = compile_library(ARM3_GENERATED)  # the wrapper's own entry, intact
    _truncate(lib, None, None)
    before = _snapshot(root, skip=lib.parent)
    monkeypatch.setenv("ARMDYN_TEST_CC_FAIL", "1")
    with pytest.raises(CompilerError, match="failed") as err:
        compile_library(ARM3_GENERATED)
    assert "No space left on device" in err.value.output
    # the damaged library went, no half-written object or library stayed
    assert sorted(p.name for p in lib.parent.iterdir()) == [f".{LIB}.lock"]
    assert _snapshot(root, skip=lib.parent) == before
    monkeypatch.delenv("ARMDYN_TEST_CC_FAIL")
    assert compile_library(ARM3_GENERATED) == lib  # the next load builds it again
    _assert_entry_clean(lib)


def test_a_full_disk_is_one_clear_error(fresh, monkeypatch):
    root, lib, _ = fresh
    _truncate(lib, None, None)
    before = _snapshot(root, skip=lib.parent)

    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    with monkeypatch.context() as mp:
        mp.setattr(cache_build, "write_file", full)
        with pytest.raises(GeneratedCodeError, match="No space left on device") as err:
            compile_library(ARM3_GENERATED)
    assert str(lib.parent) in str(err.value) and "ARMDYN_CACHE" in str(err.value)
    assert sorted(p.name for p in lib.parent.iterdir()) == [f".{LIB}.lock"]
    assert _snapshot(root, skip=lib.parent) == before
    assert compile_library(ARM3_GENERATED) == lib
    _assert_entry_clean(lib)


def test_an_unwritable_cache_is_one_clear_error(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("a file, not a folder")
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "file" / "cache"))
    with pytest.raises(GeneratedCodeError, match="cannot be written.*ARMDYN_CACHE"):
        compile_library(ARM3_GENERATED)


def test_no_compiler_for_a_damaged_entry_exits_with_one_error(fresh, tmp_path, monkeypatch):
    """Through the command line: the warning, then one error line, exit 2, no traceback."""
    root, _, _ = fresh
    cc, _ = _fake_cc(tmp_path)
    monkeypatch.setenv("CC", str(cc))
    lib = compile_library(ARM3_GENERATED)
    _truncate(lib, None, None)
    cc.unlink()  # the compiler is gone
    before = _snapshot(root, skip=lib.parent)
    env = {**os.environ, "ARMDYN_CACHE": str(root), "CC": str(cc)}
    result = subprocess.run(
        [sys.executable, "-m", "armdyn", "verify", str(ARM3_GENERATED), "--states", "1"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert "Traceback" not in result.stderr
    assert len(lines) == 2 and lines[0].startswith("armdyn: warning: ") and "truncated" in lines[0]
    assert "error" in lines[1] and "not found" in lines[1] and "$CC" in lines[1]
    assert _snapshot(root, skip=lib.parent) == before


@pytest.mark.parametrize("start", ["empty", "truncated"])
def test_concurrent_loads_build_once(start, fresh, tmp_path, expected):
    """Three processes started together: all succeed, one build (counted by the compiler)."""
    root, lib, _ = fresh
    cc, log = _fake_cc(tmp_path)
    env = {"CC": str(cc), "ARMDYN_TEST_CC_SLEEP": "0.3"}
    if start == "truncated":
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("CC", str(cc))
            lib = compile_library(ARM3_GENERATED)
        _truncate(lib, None, None)
        log.unlink()
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(ARM3_GENERATED)],
            env={**os.environ, "ARMDYN_CACHE": str(root), **env},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [e for _, e in outs]
    for stdout, _ in outs:
        _assert_correct(stdout, expected)
    parts = json.loads((ARM3_GENERATED / "manifest.json").read_text())["c_files"]["parts"]
    every = log.read_text().splitlines()
    calls = [c for c in every if "armdyn_fastcall" not in c]  # the model's library
    assert len(calls) == (parts + 1 if parts > 1 else 1), calls  # one build
    assert len(every) - len(calls) <= 1, every  # the call-path extension: once, if at all
    warnings = [line for _, err in outs for line in err.splitlines()]
    assert len(warnings) == (1 if start == "truncated" else 0), warnings
    built = [
        r.with_name(LIB)
        for r in root.rglob(LIB + ".json")
        if json.loads(r.read_text())["compiler"] == str(cc)
    ]
    assert len(built) == 1 and (start == "empty" or built[0] == lib)
    _assert_entry_clean(built[0])
