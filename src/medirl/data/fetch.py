"""Obtaining dataset files: from a local mirror folder or the public URL, always verified.

The mirror has the layout of the shared data folder (``<mirror>/<root>/<path>``);
the data dir gets the same layout. Every file is checked against the SHA-256 in
its config entry; files are written atomically (:func:`medirl.fileio.atomic_write`)
and only once verified, so an interrupted fetch never leaves a file that looks complete.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import urllib.error
import urllib.request
from pathlib import Path
from typing import Callable

from medirl.fileio import atomic_write

from .config import DatasetConfig, FileEntry

MIRROR_ENV = "MEDIRL_DATA_MIRROR"
_HOW_TO_FIX = (f"set the environment variable {MIRROR_ENV} (or the config key data_mirror, or --data-mirror) "
               "to a local folder with the layout of the shared data folder (<mirror>/<dataset root>/<file>)")


class DataFetchError(RuntimeError):
    """A dataset file could not be obtained or failed verification; the message says what to do."""


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def resolve_mirror(config_value: str | os.PathLike | None) -> Path | None:
    """The mirror folder: the config value if set, else ``$MEDIRL_DATA_MIRROR``, else None.

    A named folder that does not exist is an error naming where the value came from.
    """
    source, value = "config key data_mirror", config_value
    if value in (None, ""):
        source, value = f"environment variable {MIRROR_ENV}", os.environ.get(MIRROR_ENV) or None
    if value is None:
        return None
    path = Path(value).expanduser().resolve()
    if not path.is_dir():
        raise DataFetchError(f"data mirror {str(value)!r} (from {source}) is not a folder")
    return path


def _write_verified(dest: Path, entry: FileEntry, fill: Callable[[object], None], origin: str,
                    present: str | None) -> None:
    """Write ``dest`` with ``fill(binary file)``; it appears only once its checksum is verified.

    ``present``: the sha256 of the file ``dest`` replaces, or None. When the source's copy is that
    same file, two copies agree against the config, and the error says the config is what is wrong."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            fill(fh)
        got = sha256_file(tmp)
        if got != entry.sha256 and got == present:
            raise DataFetchError(
                f"checksum mismatch for {entry.path}: the dataset config gives sha256 {entry.sha256}, but {origin} "
                f"and the file already at {dest} agree on {got}: the sha256 in the dataset config is wrong; fix it")
        if got != entry.sha256:
            raise DataFetchError(
                f"checksum mismatch for {entry.path} from {origin}: expected sha256 {entry.sha256}, got {got}. "
                "The source file differs from the published one; point the mirror at an unmodified copy "
                f"({_HOW_TO_FIX}) or fix the sha256 in the dataset config if the publication changed")

    atomic_write(dest, write)


def _fetch_files(name: str, root_name: str, files, data_dir: str | Path, mirror: str | Path | None,
                 log: Callable[[str], None], timeout: float) -> None:
    """Make every one of ``files`` present and verified under ``<data_dir>/<root_name>/``."""
    root = Path(data_dir) / root_name
    fetched = 0
    for f in files:
        dest = root / f.path
        present = sha256_file(dest) if dest.is_file() else None
        if present == f.sha256:
            continue
        if present is not None:
            log(f"{dest}: checksum differs from the dataset config, fetching it again")
        if mirror is not None:
            src = Path(mirror) / root_name / f.path
            if not src.is_file():
                raise DataFetchError(f"{src} not found in the data mirror {mirror}; {_HOW_TO_FIX}")

            def copy(fh, src=src):
                with open(src, "rb") as s:
                    shutil.copyfileobj(s, fh)

            _write_verified(dest, f, copy, str(src), present)
        else:
            def download(fh, url=f.url):
                try:
                    with urllib.request.urlopen(url, timeout=timeout) as resp:
                        shutil.copyfileobj(resp, fh)
                except (urllib.error.URLError, OSError) as exc:
                    raise DataFetchError(
                        f"could not download {name}/{f.path} from {url} ({exc}); "
                        f"without network access, {_HOW_TO_FIX}") from exc

            _write_verified(dest, f, download, f.url, present)
        fetched += 1
    if fetched:
        log(f"{name}: fetched and verified {fetched} file(s) into {root}")


def fetch_dataset(entry: DatasetConfig, data_dir: str | Path, mirror: str | Path | None = None,
                  log: Callable[[str], None] = print, timeout: float = 60.0) -> dict[str, str]:
    """Make every file of ``entry`` present and verified under ``<data_dir>/<root>/`` (and its
    scene context's files under ``<data_dir>/<scene_context.root>/``).

    Files already present with the right checksum are left alone; otherwise they
    are copied from ``mirror`` (when given) or downloaded from their URL.
    Returns ``{path relative to the data dir: sha256}`` (:meth:`DatasetConfig.checksums`).
    """
    for root, files in entry.file_sets():
        _fetch_files(entry.name, root, files, data_dir, mirror, log, timeout)
    return entry.checksums()


def verify_present(entry: DatasetConfig, data_dir: str | Path, paths: list[str]) -> None:
    """Every file in ``paths`` exists under the data dir with its configured checksum."""
    for p in paths:
        f = entry.file_entry(p)
        dest = Path(data_dir) / entry.root / p
        if not dest.is_file():
            raise DataFetchError(f"{dest} is missing; run fetch_dataset (python -m medirl baseline fetches it) "
                                 f"or {_HOW_TO_FIX}")
        got = sha256_file(dest)
        if got != f.sha256:
            raise DataFetchError(f"{dest}: sha256 {got} does not match the dataset config ({f.sha256}); "
                                 f"restore it with `python -m medirl fetch --dataset {entry.name} --data-dir "
                                 f"{data_dir}` (copies or downloads again only the files that differ), then run "
                                 "snakemake again: only the failed jobs run")
