"""Files that appear whole or not at all, and values as plain JSON.

Every file the package writes for a reader to trust (a History's batches and meta, config.json,
a report page, Optuna storage, a stored MJX program, the recorded speeds) goes through
`replaced`: the content is written to a hidden temporary file beside the target, flushed to disk,
renamed onto the target and the directory entry fsynced. A process killed at any moment leaves
the old file or the new one, never a torn one, and two processes writing the same target never
share a temporary name.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["atomic_write", "fsync_dir", "json_scalar", "plain", "replaced", "write_text"]


def fsync_dir(path: str | os.PathLike) -> None:
    """Make a rename in directory `path` durable (its entry, not only the file's bytes).

    Args:
        path: the directory.

    Raises:
        OSError: it cannot be opened.
    """
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def replaced(path: str | os.PathLike, suffix: str = "") -> Iterator[Path]:
    """A temporary path to fill; on a clean exit it replaces `path` atomically and durably.

    Args:
        path: the file to write. Its directory must exist.
        suffix: appended to the temporary name (a format that reads its suffix, say).

    Yields:
        A hidden, unique path beside `path` (`.NAME.tmp-PID-XXXX`), created empty.

    Raises:
        OSError: the directory cannot be written. On any error the temporary file is removed
        and `path` is left as it was.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.tmp-{os.getpid()}-", suffix=suffix
    )
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o644)  # mkstemp's 0600 would keep a shared run's files from its group
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    fsync_dir(path.parent)


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> None:
    """Write `path` through `write(fileobj)` so it appears whole or not at all.

    Args:
        path: the file; its directory must exist.
        write: called once with the temporary file, opened for binary writing.

    Raises:
        OSError: the directory cannot be written (`path` is then left as it was).
    """
    with replaced(path) as tmp, open(tmp, "wb") as f:
        write(f)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically.

    Args:
        path: the file; its directory must exist.
        text: the content.

    Returns:
        `path`, as a Path.

    Raises:
        OSError: the directory cannot be written.
    """
    atomic_write(path, lambda f: f.write(text.encode()))
    return Path(path)


def plain(obj: Any) -> Any:
    """`obj` as plain JSON types, so a value compares equal to what a saved file reads back.

    Args:
        obj: JSON-serialisable data; NumPy scalars are converted (`json_scalar`).

    Returns:
        A JSON round trip of it: tuples become lists, keys strings.

    Raises:
        TypeError: something JSON cannot hold.
    """
    return json.loads(json.dumps(obj, default=json_scalar))


def json_scalar(x: Any) -> Any:
    """A NumPy or Python scalar as a JSON value.

    Args:
        x: a scalar (or a one-element array).

    Returns:
        bool, int or float; a non-finite float becomes None.
    """
    x = np.asarray(x).item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
