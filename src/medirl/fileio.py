"""Atomic file writes: a reader (or a rerun after a crash) sees the old file or the new one.

Every output of the package that a later job or a reader depends on (checkpoints,
tables, window files, fetched data, the report) is written through
:func:`atomic_write`: the content goes to a temporary file in the target's folder
(same file system, so the final :func:`os.replace` is an atomic rename) and only a
complete file is renamed over the target; on any error the temporary file is
removed and the target is left as it was.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

__all__ = ["atomic_write"]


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
