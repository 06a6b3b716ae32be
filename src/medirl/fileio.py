"""Atomic file writes: a reader (or a rerun after a crash) sees the old file or the new one.

Every output of the package that a later job or a reader depends on (checkpoints,
tables, window files, fetched data, the report) is written through
:func:`atomic_write`: the content goes to a temporary file in the target's folder
(same file system, so the final :func:`os.replace` is an atomic rename) and only a
complete file is renamed over the target; on any error the temporary file is
removed and the target is left as it was.

An atomic write cannot protect a finished file from later damage (a full disk during a
copy, a truncation by hand, a flipped byte): :func:`npz_problem` reads an ``.npz`` file's
zip structure and every member through (each member's CRC-32), and
:class:`CorruptFileError` is what a reader raises for a file it cannot read or that is not
the file it expects, naming the file and the command that rebuilds exactly it
(:func:`rebuild_advice`).
"""

from __future__ import annotations

import os
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Callable

__all__ = ["atomic_write", "CorruptFileError", "npz_problem", "rebuild_advice"]


def rebuild_advice(*paths: str | os.PathLike) -> str:
    """The one command that rebuilds exactly ``paths`` (workflow outputs, relative to the study folder).

    A plain ``snakemake`` does not rebuild a deleted intermediate while the final tables are
    up to date, and one that rebuilds it later, for another job, reruns every job that reads
    it; naming the files as targets rebuilds them now, the same files from the same inputs
    and seed, and the jobs that read them stay done.
    """
    named = " ".join(str(p) for p in paths)
    what = "it" if len(paths) == 1 else "them"
    return (f"to rebuild exactly {what}, run `rm -rf {named} && snakemake --cores 1 {named}` with the "
            "--configfile options of the study, then run the study as before")


class CorruptFileError(ValueError):
    """An intermediate file exists but cannot be read, or is not the file its reader expects; the message names it."""

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        super().__init__(f"{path}: {problem}; {rebuild_advice(path)}")
        self.path = Path(path)


_CHUNK = 1 << 20
"""Bytes read at a time when a member is read through for its CRC."""


def npz_problem(path: str | os.PathLike) -> str | None:
    """Why the ``.npz`` (zip) file ``path`` is unreadable, or None when it is sound.

    Reads the zip directory, checks that every member lies inside the file (a truncated
    file is found without decompressing anything), then reads every member through, so
    that a damaged byte anywhere fails its member's CRC-32 (about 1 s per 300 MB of arrays).
    """
    size = os.path.getsize(path)
    try:
        with zipfile.ZipFile(path) as z:
            members = z.infolist()
            if not members:
                return "an .npz file without arrays"
            end = max(m.header_offset + m.compress_size for m in members)
            if end > size:
                return f"an .npz member ends at byte {end}, beyond the file's {size} bytes"
            for member in members:
                try:
                    with z.open(member) as fh:
                        while fh.read(_CHUNK):
                            pass
                except (zipfile.BadZipFile, OSError, EOFError, ValueError, zlib.error) as exc:
                    return f"its array {member.filename} is damaged ({exc})"
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        return f"not a readable .npz file ({exc})"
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
