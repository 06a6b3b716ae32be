"""Atomic file writes: a reader (or a rerun after a crash) sees the old file or the new one.

Every output of the package that a later job or a reader depends on (checkpoints,
tables, window files, fetched data, the report) is written through
:func:`atomic_write`: the content goes to a temporary file in the target's folder
(same file system, so the final :func:`os.replace` is an atomic rename) and only a
complete file is renamed over the target; on any error the temporary file is
removed and the target is left as it was.

An atomic write cannot protect a finished file from later damage (a full disk during a
copy, a truncation by hand): :func:`npz_problem` checks an ``.npz`` file's zip structure
without reading its arrays, and :class:`CorruptFileError` is what a reader raises for a
file it cannot read, naming the file and how to rebuild it.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path
from typing import Callable

__all__ = ["atomic_write", "CorruptFileError", "npz_problem"]

REBUILD_ADVICE = ("delete it and run snakemake again: the rule that writes it rebuilds it (the same file, "
                  "from the same inputs and seed) when a job needs it, and the finished results stay")
"""What to do with a damaged intermediate file of the workflow."""


class CorruptFileError(ValueError):
    """An intermediate file exists but cannot be read (truncated or damaged); the message names it."""

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        super().__init__(f"{path}: {problem}; the file is truncated or damaged: {REBUILD_ADVICE}")
        self.path = Path(path)


def npz_problem(path: str | os.PathLike) -> str | None:
    """Why the ``.npz`` (zip) file ``path`` is unreadable, or None when its structure is sound.

    Reads only the zip directory and checks that every member lies inside the file, so a
    truncated file is found in well under a millisecond whatever its size; a damaged byte
    inside a member is found when it is read (its CRC), by the reader.
    """
    size = os.path.getsize(path)
    try:
        with zipfile.ZipFile(path) as z:
            members = z.infolist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        return f"not a readable .npz file ({exc})"
    if not members:
        return "an .npz file without arrays"
    end = max(m.header_offset + m.compress_size for m in members)
    if end > size:
        return f"an .npz member ends at byte {end}, beyond the file's {size} bytes"
    return None


def atomic_write(path: str | os.PathLike, write_fn: Callable[[Path], object]) -> Path:
    """Call ``write_fn(tmp)`` on a temporary path beside ``path``, then rename it over ``path``.

    ``tmp`` is an existing empty file ``.<name>.<random>.tmp<suffix>`` in the same
    folder: hidden, and ending in the target's own suffix so that writers which pick
    the format from the file name (``np.savez`` appends ``.npz`` otherwise, pandas
    infers compression) write what they would write to ``path``. Its permissions are
    those of a file created normally (``0o666`` less the umask), not ``mkstemp``'s
    ``0o600``. Missing parent folders are created.

    Raises whatever ``write_fn`` raises, after removing the temporary file; ``path``
    is then untouched. Returns ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    tmp = Path(name)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        write_fn(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
