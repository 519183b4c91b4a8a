"""Controllers generated into the cache, for the simulator: one folder per (model, law,
structure), keyed by the model's manifest, the law and armdyn's control sources, generated
once (under a ``flock``) and compiled with the compile cache."""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import functools
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from ..derive.errors import GeneratedCodeError
from ..derive.loader import CompiledModel
from ..derive.manifest import MANIFEST_FILE
from .generate import MANIFEST, control_digest, law_files, with_marker
from .law_spec import LawName, Structure
from .loader import Controller, cache_root, compiled


def _key(model: CompiledModel, law: LawName, structure: Structure) -> str:
    h = hashlib.sha256((model.folder / MANIFEST_FILE).read_bytes())
    h.update(json.dumps([law, structure.as_dict()], sort_keys=True).encode())
    h.update(control_digest().encode())
    return h.hexdigest()[:24]


def _generate(folder: Path, model: CompiledModel, law: LawName, structure: Structure) -> None:
    command = f"armdyn controller {model.folder} --law {law}  # the simulator's, in the cache"
    files, doc, _, _ = law_files(model, law, structure, command)
    files = with_marker(files, doc)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=folder.parent))
    try:
        for name, text in files.items():
            (tmp / name).write_text(text)
        os.replace(tmp, folder)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@functools.lru_cache(maxsize=64)
def _library(folder: Path) -> tuple[ctypes.CDLL, dict[str, Any]]:
    manifest: dict[str, Any] = json.loads((folder / MANIFEST).read_text())
    return compiled(folder, manifest["prefix"], manifest["c_files"], folder), manifest


def law_controller(model: CompiledModel, law: LawName, structure: Structure) -> Controller:
    """A new, uninitialized :class:`controller.loader.Controller` of ``law`` on ``model``
    (call ``init`` with every parameter).

    Raises:
        GeneratedCodeError: the cache cannot be written.
        CompilerError: the generated C does not compile.
    """
    folder = cache_root() / _key(model, law, structure)
    if not (folder / MANIFEST).is_file():
        try:
            folder.parent.mkdir(parents=True, exist_ok=True)
            lock = (folder.parent / f"{folder.name}.lock").open("a")
        except OSError as err:
            raise GeneratedCodeError(
                folder.parent,
                f"cannot be created ({err.strerror}); set ARMDYN_CACHE to a writable folder",
            ) from err
        with contextlib.closing(lock):
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
            if not (folder / MANIFEST).is_file():
                _generate(folder, model, law, structure)
    lib, manifest = _library(folder)
    return Controller(lib, manifest, folder)
