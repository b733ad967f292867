"""Atomic file writes: a temp file in the target's folder, fsync, rename. A reader never sees half a file."""
from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, Union


PathLike = Union[str, "os.PathLike[str]"]
SHIPPED_FILE_MODE = 0o644  # mkstemp creates 0600; shipped files (weights, agents, models) are world-readable


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (the folder is created); returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + target.name + ".", suffix=".tmp", dir=str(target.parent))
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, SHIPPED_FILE_MODE)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def atomic_write_json(path: PathLike, doc: Any, indent: int = 2, allow_nan: bool = True) -> Path:
    """``doc`` as JSON, atomically, with a trailing newline."""
    return atomic_write_bytes(path, (json.dumps(doc, indent=indent, allow_nan=allow_nan) + "\n").encode("utf-8"))


def atomic_save(save: Callable[[BinaryIO], Any], path: PathLike) -> Path:
    """What ``save`` writes into a file object (a stable-baselines3 model's ``save``, its ``save_replay_buffer``),
    atomically: serialised in memory first, then :func:`atomic_write_bytes`."""
    buffer = io.BytesIO()
    save(buffer)
    return atomic_write_bytes(path, buffer.getvalue())
