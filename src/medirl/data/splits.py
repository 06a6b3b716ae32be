"""Named splits (train / val / test windows) and their on-disk cache.

``leave_out`` (ETH/UCY Social-GAN protocol, ``/work/shared/data/README.md``): the
test set is the ``test_part`` file (``all_data/``) of the test scenes; train and
val are the ``train/`` and ``val/`` files of every other scene.

``random`` (THÖR-MAGNI ``scenario5``): the tracks of every scene's ``part`` are
shuffled with the fixed split seed; the first ``test_fraction`` (rounded) form
the test set, then ``val_fraction`` of the rest the validation set, the remainder
the training set. Splitting by track keeps all windows of one track together.

The cache file ``<cache_dir>/<dataset>/<split>.npz`` stores the three parts and a
key = SHA-256 of (dataset config, split name, checksums of the files read, source
of this subpackage); a different key means the file is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

from .config import DatasetConfig
from .cutting import cut_windows
from .fetch import verify_present
from .loaders import load_tracks
from .windows import SplitData, Windows


def _code_version() -> str:
    """Hash of this subpackage's source, so a code change invalidates cached windows."""
    h = hashlib.sha256()
    for p in sorted(Path(__file__).parent.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _files_for(cfg: DatasetConfig, split_name: str) -> dict[str, list[tuple[str, str]]]:
    """Part role (train/val/test or 'all') -> [(scene, path relative to root)]."""
    if split_name not in cfg.splits:
        raise ValueError(f"datasets.{cfg.name}.splits: unknown split {split_name!r}; "
                         f"defined: {sorted(cfg.splits)}")
    spec = cfg.splits[split_name]
    if spec.kind == "leave_out":
        others = [s for s in cfg.scenes if s not in spec.test_scenes]
        return {
            "test": [(s, cfg.parts[spec.test_part].format(scene=s)) for s in spec.test_scenes],
            "train": [(s, cfg.parts[spec.train_part].format(scene=s)) for s in others],
            "val": [(s, cfg.parts[spec.val_part].format(scene=s)) for s in others],
        }
    return {"all": [(s, cfg.parts[spec.part].format(scene=s)) for s in cfg.scenes]}


def cache_key(cfg: DatasetConfig, split_name: str) -> str:
    files = sorted({p for lst in _files_for(cfg, split_name).values() for _, p in lst})
    payload = {"dataset": cfg.to_dict(), "split": split_name,
               "files": {p: cfg.file_entry(p).sha256 for p in files}, "code": _code_version()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def _read(cfg: DatasetConfig, files: list[tuple[str, str]], data_dir: Path, log) -> tuple[Windows, np.ndarray]:
    parts, keys = [], []
    for scene, rel in files:
        tracks = load_tracks(data_dir / cfg.root / rel, scene, cfg.format, cfg.neighbours, log=log)
        w, track = cut_windows(tracks, cfg.windowing, cfg.min_peds, log=log)
        parts.append(w)
        keys.append(np.char.add(np.char.add(scene, ":"), track.astype(str)))
    return Windows.concat(parts), np.concatenate(keys)


def _random_split(cfg: DatasetConfig, split_name: str, windows: Windows, track_key: np.ndarray) -> SplitData:
    spec = cfg.splits[split_name]
    tracks = np.unique(track_key)  # sorted, so the split depends only on the seed and the data
    perm = np.random.default_rng(spec.seed).permutation(len(tracks))
    n_test = int(round(spec.test_fraction * len(tracks)))
    n_val = int(round(spec.val_fraction * (len(tracks) - n_test)))
    role = np.empty(len(tracks), dtype=object)
    role[perm[:n_test]] = "test"
    role[perm[n_test:n_test + n_val]] = "val"
    role[perm[n_test + n_val:]] = "train"
    window_role = role[np.searchsorted(tracks, track_key)]
    return SplitData(**{r: windows.take(np.flatnonzero(window_role == r)) for r in ("train", "val", "test")})


def _check_nonempty(cfg: DatasetConfig, split_name: str, role: str, w: Windows) -> Windows:
    if len(w) == 0:
        raise ValueError(f"datasets.{cfg.name}.splits.{split_name}: the {role} set has no windows")
    return w


def build_split(cfg: DatasetConfig, split_name: str, data_dir: str | Path,
                log: Callable[[str], None] = print) -> SplitData:
    """Parse the split's files and cut its windows (no cache)."""
    data_dir = Path(data_dir)
    files = _files_for(cfg, split_name)
    verify_present(cfg, data_dir, sorted({p for lst in files.values() for _, p in lst}))
    if "all" in files:
        windows, keys = _read(cfg, files["all"], data_dir, log)
        split = _random_split(cfg, split_name, windows, keys)
    else:
        split = SplitData(**{r: _read(cfg, files[r], data_dir, log)[0] for r in ("train", "val", "test")})
    for role, w in split.items():
        _check_nonempty(cfg, split_name, role, w)
    return split


def load_part(cfg: DatasetConfig, split_name: str, role: str, data_dir: str | Path,
              log: Callable[[str], None] = print) -> Windows:
    """Only the ``role`` (train/val/test) windows of a split, reading only that part's files
    (a ``random`` split needs all its files anyway). No cache."""
    if role not in ("train", "val", "test"):
        raise ValueError(f"load_part: role must be train, val or test, got {role!r}")
    files = _files_for(cfg, split_name)
    if "all" in files:
        return getattr(build_split(cfg, split_name, data_dir, log=log), role)
    verify_present(cfg, Path(data_dir), [p for _, p in files[role]])
    return _check_nonempty(cfg, split_name, role, _read(cfg, files[role], Path(data_dir), log)[0])


def load_split(dataset_cfg: DatasetConfig, split_name: str, data_dir: str | Path,
               cache_dir: str | Path | None = None, log: Callable[[str], None] = print) -> SplitData:
    """Train/val/test windows of ``split_name``; cached under ``cache_dir`` when given.

    The files must be present and verified under ``data_dir`` (see ``fetch_dataset``).
    """
    started = time.perf_counter()
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / dataset_cfg.name / f"{split_name}.npz"
        key = cache_key(dataset_cfg, split_name)
        if path.is_file():
            with np.load(path, allow_pickle=False) as z:
                cached_key = str(z["cache_key"]) if "cache_key" in z.files else None
            if cached_key == key:
                split = SplitData.load(path)
                log(f"{dataset_cfg.name}/{split_name}: loaded cached windows from {path}")
                return split
    split = build_split(dataset_cfg, split_name, data_dir, log=log)
    if path is not None:
        split.save(path, extra={"cache_key": np.str_(key)})
    sizes = ", ".join(f"{r} {len(w)}" for r, w in split.items())
    log(f"{dataset_cfg.name}/{split_name}: {sizes} windows ({time.perf_counter() - started:.2f} s)")
    return split
