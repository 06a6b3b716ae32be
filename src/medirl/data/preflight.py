"""Cheap checks of a study's dataset entries against the files already fetched, before any job.

A mistake in a ``datasets:`` entry (a column index or name, a sha256) found only by the first
job that reads the data makes that job fail after Snakemake has deleted its output, so reverting
the entry reruns everything downstream of it. What can be seen in milliseconds is checked when the
workflow starts instead (:func:`entry_problems`):

* the first lines of every trajectory file of a split the study runs, where the file is already
  under the data dir, parse with the entry's ``format`` (:func:`medirl.data.loaders.check_first_lines`);
* every file of the entry already under the data dir has the entry's sha256, unless the mirror's
  copy has it (then ``fetch_data`` restores the file from the mirror) or nothing shows which of
  the two is wrong (then ``fetch_data`` decides). The entry is wrong when the file under the data
  dir and the mirror's copy agree with each other, or when the file is still the one verified
  before (``resources/checksums/<dataset>.sha256``) and the entry's sha256 has changed.
"""

from __future__ import annotations

from pathlib import Path

from .config import DatasetConfig
from .fetch import sha256_file
from .loaders import DataValidationError, check_first_lines
from .splits import split_files


def verified_checksums(path: str | Path) -> dict[str, str]:
    """Path relative to the data dir -> sha256 of a checksum file written by rule ``fetch_data``
    (``sha256sum`` format); empty when there is none."""
    path = Path(path)
    if not path.is_file():
        return {}
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        sha, sep, name = line.partition("  ")
        if sep:
            out[name] = sha
    return out


def entry_problems(cfg: DatasetConfig, split_names: list[str], data_dir: str | Path, mirror: Path | None,
                   verified: dict[str, str]) -> list[str]:
    """What is wrong with dataset entry ``cfg`` (config ``datasets.<name>``) as far as the files
    already under ``data_dir`` show (module docstring), one message per problem naming the file and key.

    ``split_names``: the splits of ``cfg`` the study runs; ``mirror``: the data mirror or None;
    ``verified``: the checksums the last ``fetch_data`` of the dataset verified (:func:`verified_checksums`).
    """
    data_dir = Path(data_dir)
    where = f"datasets.{cfg.name}"
    problems, intact = [], set()
    for root, files in cfg.file_sets():
        for f in files:
            present = data_dir / root / f.path
            if not present.is_file():
                continue
            got = sha256_file(present)
            if got == f.sha256:
                intact.add(present)
                continue
            copy = mirror / root / f.path if mirror is not None else None
            if copy is not None and copy.is_file():
                mirrored = sha256_file(copy)
                if mirrored == f.sha256:
                    continue  # fetch_data restores the file from the mirror
                if mirrored == got:
                    problems.append(f"{where}: the sha256 of {root}/{f.path} is {f.sha256}, but the file under "
                                    f"{data_dir} and the mirror's copy {copy} agree on {got}: fix the sha256 in the "
                                    "dataset entry")
                    continue
            if verified.get(f"{root}/{f.path}") == got:
                problems.append(f"{where}: the sha256 of {root}/{f.path} changed to {f.sha256}, but {present} is "
                                f"still the file verified with {got}: fix the sha256 in the dataset entry, or, "
                                f"if the published file changed, delete {present} so that fetch_data fetches it again")
    files = dict.fromkeys(data_dir / cfg.root / rel for split in split_names for rel in split_files(cfg, split))
    for path in files:
        if path in intact:  # a file fetch_data will replace is checked when it has
            try:
                check_first_lines(path, cfg.format)
            except DataValidationError as exc:  # one format: its first misfit says what to fix
                problems.append(f"{where}.format: {exc}")
                break
    return problems
