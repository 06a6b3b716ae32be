"""Named splits (train / val / test windows) and their on-disk cache.

``leave_out`` (ETH/UCY Social-GAN protocol, ``/work/shared/data/README.md``): the
test set is the ``test_part`` file (``all_data/``) of the test scenes; train and
val are the ``train/`` and ``val/`` files of every other scene. With
``val_fraction`` instead of ``val_part`` (a dataset whose scenes have one file
each), the validation set is carved out of the other scenes' ``train_part`` by
track: the tracks (pedestrian id per file) are shuffled with ``val_seed`` and
``round(val_fraction × tracks)`` of them validate, so no pedestrian has windows
in both train and val (a validation pedestrian may still be a neighbour in a
training window, as in any split of one recording). With ``val_scenes`` (leave-one-scene-out
validation), those scenes are held out of training and their ``val_part`` alone validates:
a setting chosen on them is judged on a scene the net never saw, as the test scenes are.

``random`` (THÖR-MAGNI ``scenario5``): the tracks of every scene's ``part`` are
shuffled with the fixed split seed; the first ``test_fraction`` (rounded) form
the test set, then ``val_fraction`` of the rest the validation set, the remainder
the training set. Splitting by track keeps all windows of one track together.

The cache file ``<cache_dir>/<dataset>/<split>.npz`` (:meth:`medirl.layout.SplitKey.windows_npz`) stores the three parts and a
key = SHA-256 of (dataset config with this split's spec alone, split name, checksums of
the files read, source of this subpackage); a different key means the file is rebuilt,
and another split added to the dataset leaves it alone.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

from medirl.fileio import CorruptFileError
from medirl.layout import SplitKey

from .config import DatasetConfig, RandomSplit
from .cutting import cut_windows
from .fetch import verify_present
from .loaders import load_tracks
from .windows import SplitData, Windows, file_identity, read_npz


def _code_version() -> str:
    """Hash of this subpackage's source, so a code change invalidates cached windows."""
    h = hashlib.sha256()
    for p in sorted(Path(__file__).parent.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _files_for(cfg: DatasetConfig, split_name: str) -> dict[str, list[tuple[str, str]]]:
    """Source -> [(scene, path relative to root)]. Sources: ``test``, ``train`` and ``val``
    (read as they are), ``train_val`` (val carved from train by track) and ``all`` (random)."""
    if split_name not in cfg.splits:
        raise ValueError(f"datasets.{cfg.name}.splits: unknown split {split_name!r}; "
                         f"defined: {sorted(cfg.splits)}")
    spec = cfg.splits[split_name]
    if isinstance(spec, RandomSplit):
        return {"all": [(s, cfg.parts[spec.part].format(scene=s)) for s in cfg.scenes]}
    others = spec.training_scenes(cfg.scenes)
    files = {"test": [(s, cfg.parts[spec.test_part].format(scene=s)) for s in spec.test_scenes]}
    train = [(s, cfg.parts[spec.train_part].format(scene=s)) for s in others]
    if spec.val_fraction is not None:
        return {**files, "train_val": train}
    val_from = spec.val_scenes or others  # held-out scenes, or the later frames of every training scene
    return {**files, "train": train, "val": [(s, cfg.parts[spec.val_part].format(scene=s)) for s in val_from]}


def _source(files: dict[str, list[tuple[str, str]]], role: str) -> str:
    """Which source of :func:`_files_for` gives the windows of ``role``."""
    return next(src for src in (role, "train_val", "all") if src in files)


def split_files(cfg: DatasetConfig, split_name: str) -> list[str]:
    """The trajectory files (paths relative to the dataset's root) that the split's windows are cut from, sorted."""
    return sorted({p for lst in _files_for(cfg, split_name).values() for _, p in lst})


def cache_key(cfg: DatasetConfig, split_name: str) -> str:
    """Key of a split's cache file: the dataset config with this split's spec only (another
    split added or changed leaves it alone), the checksums of the files read, this code."""
    files = split_files(cfg, split_name)
    dataset = {**cfg.to_dict(), "splits": {split_name: dataclasses.asdict(cfg.splits[split_name])}}
    payload = {"dataset": dataset, "split": split_name,
               "files": {p: cfg.file_entry(p).sha256 for p in files}, "code": _code_version()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def _read(cfg: DatasetConfig, files: list[tuple[str, str]], data_dir: Path, log) -> tuple[Windows, np.ndarray]:
    """The windows of ``files`` and each window's track key ``scene:track`` (a pedestrian of one file)."""
    parts, keys = [], []
    for scene, rel in files:
        tracks = load_tracks(data_dir / cfg.root / rel, scene, cfg.format, cfg.neighbours, log=log)
        w, track = cut_windows(tracks, cfg.windowing, cfg.min_peds, log=log)
        parts.append(w)
        keys.append(np.char.add(np.char.add(scene, ":"), track.astype(str)))
    return Windows.concat(parts), np.concatenate(keys)


def _deal(windows: Windows, track_key: np.ndarray, seed: int,
          shares: tuple[tuple[str, float], ...]) -> dict[str, Windows]:
    """Deal whole tracks out to roles: the tracks are shuffled with ``seed``, then each
    ``(role, fraction)`` of ``shares`` in turn takes ``round(fraction × tracks left)`` of
    them, and ``train`` the rest. All windows of one track go to the same role."""
    tracks = np.unique(track_key)  # sorted, so the deal depends only on the seed and the data
    perm = np.random.default_rng(seed).permutation(len(tracks))
    role = np.full(len(tracks), "train", dtype=object)
    start = 0
    for name, fraction in shares:
        n = int(round(fraction * (len(tracks) - start)))
        role[perm[start:start + n]] = name
        start += n
    window_role = role[np.searchsorted(tracks, track_key)]
    return {r: windows.take(np.flatnonzero(window_role == r)) for r in (*(n for n, _ in shares), "train")}


def _check_nonempty(cfg: DatasetConfig, split_name: str, role: str, w: Windows) -> Windows:
    if len(w) == 0:
        raise ValueError(f"datasets.{cfg.name}.splits.{split_name}: the {role} set has no windows")
    return w


def _load_roles(cfg: DatasetConfig, split_name: str, roles: tuple[str, ...], data_dir: Path,
                log: Callable[[str], None]) -> dict[str, Windows]:
    """The windows of each of ``roles``, reading (and verifying) only the files they come from."""
    files = _files_for(cfg, split_name)  # first: it names an unknown split
    spec = cfg.splits[split_name]
    sources = sorted({_source(files, r) for r in roles})
    verify_present(cfg, data_dir, sorted({p for src in sources for _, p in files[src]}))
    out: dict[str, Windows] = {}
    for src in sources:
        windows, keys = _read(cfg, files[src], data_dir, log)
        if src == "all":
            out.update(_deal(windows, keys, spec.seed, (("test", spec.test_fraction), ("val", spec.val_fraction))))
        elif src == "train_val":
            out.update(_deal(windows, keys, spec.val_seed, (("val", spec.val_fraction),)))
        else:
            out[src] = windows
    return {r: _check_nonempty(cfg, split_name, r, out[r]) for r in roles}


def build_split(cfg: DatasetConfig, split_name: str, data_dir: str | Path,
                log: Callable[[str], None] = print) -> SplitData:
    """Parse the split's files and cut its windows (no cache)."""
    return SplitData(**_load_roles(cfg, split_name, ("train", "val", "test"), Path(data_dir), log))


def load_part(cfg: DatasetConfig, split_name: str, role: str, data_dir: str | Path,
              log: Callable[[str], None] = print) -> Windows:
    """Only the ``role`` (train/val/test) windows of a split, reading only the files that
    part comes from (a ``random`` split needs all its files, a carved val its train files). No cache."""
    if role not in ("train", "val", "test"):
        raise ValueError(f"load_part: role must be train, val or test, got {role!r}")
    return _load_roles(cfg, split_name, (role,), Path(data_dir), log)[role]


def load_split(dataset_cfg: DatasetConfig, split_name: str, data_dir: str | Path,
               cache_dir: str | Path | None = None, log: Callable[[str], None] = print) -> SplitData:
    """Train/val/test windows of ``split_name``; cached under ``cache_dir`` when given.

    The files must be present and verified under ``data_dir`` (see ``fetch_dataset``).
    """
    started = time.perf_counter()
    path = None
    if cache_dir is not None:
        path = Path(SplitKey(dataset_cfg.name, split_name).windows_npz(cache_dir))
        key = cache_key(dataset_cfg, split_name)
        if path.is_file():
            try:
                cached_key = read_npz(path, lambda z: str(z["cache_key"]) if "cache_key" in z.files else None)
                split = SplitData.load(path) if cached_key == key else None
            except CorruptFileError as exc:  # a cache: rebuilt below
                log(f"{exc}; rebuilding it")
                split = None
            if split is not None:
                log(f"{dataset_cfg.name}/{split_name}: loaded cached windows from {path}")
                return split
    split = build_split(dataset_cfg, split_name, data_dir, log=log)
    if path is not None:
        split.save(path, identity=file_identity(SplitKey(dataset_cfg.name, split_name)), extra={"cache_key": np.str_(key)})
    sizes = ", ".join(f"{r} {len(w)}" for r, w in split.items())
    log(f"{dataset_cfg.name}/{split_name}: {sizes} windows ({time.perf_counter() - started:.2f} s)")
    return split
