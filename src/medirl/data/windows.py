"""The window container shared by every module (``docs/DESIGN.md``, "Core data structure").

A window is 8 observed + 12 future samples of one pedestrian at ``dt`` seconds, in
metres in the world frame, with the other pedestrians' observed positions at the
same 8 times (NaN where a neighbour is absent).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from medirl.fileio import CorruptFileError, atomic_write, npz_problem
from medirl.layout import Cell, SplitKey
from medirl.settings import HORIZON

OBS_LEN = 8
"""Observed samples per window (3.2 s at 0.4 s)."""
PRED_LEN = HORIZON
"""Future samples per window (4.8 s at 0.4 s): the forecast horizon, :data:`medirl.settings.HORIZON`."""
SEQ_LEN = OBS_LEN + PRED_LEN

_FIELDS = ("obs", "fut", "neighbours", "window_id", "scene")

FILE_FORMAT = 1
"""Version of the workflow's window files (:func:`file_identity`); a file of another version is refused."""
IDENTITY = "identity"
"""The member of a workflow window file that says what it holds (:func:`file_identity`)."""


def file_identity(key: SplitKey | Cell) -> str:
    """What the workflow's window file of ``key`` holds, stored in it and compared by every reader:
    a split's cut windows (:class:`~medirl.layout.SplitKey`) or a cell's draw
    (:class:`~medirl.layout.Cell`), and :data:`FILE_FORMAT`. A file copied over another
    split's or cell's file is then refused, not read as that split's windows."""
    kind = "windows of split" if isinstance(key, SplitKey) else "draw of cell"
    return f"{kind} {key.path()}, format {FILE_FORMAT}"


@dataclass(frozen=True)
class Windows:
    """One row per window; see DESIGN.md for the shapes."""

    obs: np.ndarray
    """float64 (N, 8, D) observed positions, D = 3 if has_z else 2."""
    fut: np.ndarray
    """float64 (N, 12, D) future positions (ground truth)."""
    neighbours: np.ndarray
    """float64 (N, M, 8, D) neighbours' observed positions at the same 8 times, NaN-padded."""
    window_id: np.ndarray
    """str (N,) stable id ``scene:first_time_stamp:track``."""
    scene: np.ndarray
    """str (N,) source scene."""
    dt: float
    """Seconds per step."""
    has_z: bool
    """Whether the last coordinate is height z."""

    def __post_init__(self) -> None:
        d = 3 if self.has_z else 2
        n = len(self.obs)
        expected = {"obs": (n, OBS_LEN, d), "fut": (n, PRED_LEN, d)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"Windows.{name}: expected shape {shape}, got {getattr(self, name).shape}")
        nb = self.neighbours
        if nb.ndim != 4 or nb.shape[0] != n or nb.shape[2:] != (OBS_LEN, d):
            raise ValueError(f"Windows.neighbours: expected shape ({n}, M, {OBS_LEN}, {d}), got {nb.shape}")
        for name in ("window_id", "scene"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"Windows.{name}: expected shape ({n},), got {getattr(self, name).shape}")

    def __len__(self) -> int:
        return len(self.obs)

    def take(self, indices: Sequence[int] | np.ndarray) -> "Windows":
        """Rows ``indices`` (neighbour padding trimmed to the new maximum count)."""
        idx = np.asarray(indices, dtype=np.int64)
        nb = self.neighbours[idx]
        present = ~np.isnan(nb[..., 0]).all(axis=-1)  # (n, M): neighbour seen at least once
        m = int(present.sum(axis=1).max()) if len(idx) else 0
        # Neighbours are packed to the front of the M axis by the loader, so trimming is safe.
        return Windows(obs=self.obs[idx], fut=self.fut[idx], neighbours=nb[:, :m], window_id=self.window_id[idx],
                       scene=self.scene[idx], dt=self.dt, has_z=self.has_z)

    def chunks(self, size: int) -> Iterator[tuple[slice, "Windows"]]:
        """Consecutive parts of at most ``size`` windows (:meth:`take`), each with its row slice.

        For bounding the per-window temporaries of a large set; the slice indexes any
        array aligned with these windows (their lattice geometry, an output buffer).
        """
        if size < 1:
            raise ValueError(f"Windows.chunks: size must be >= 1, got {size}")
        for lo in range(0, len(self), size):
            rows = slice(lo, min(lo + size, len(self)))
            yield rows, self.take(np.arange(rows.start, rows.stop))

    @staticmethod
    def concat(parts: Sequence["Windows"]) -> "Windows":
        """Stack windows of the same ``dt``/``has_z``; the neighbour axis is NaN-padded to the largest M."""
        if not parts:
            raise ValueError("Windows.concat: nothing to concatenate")
        dt, has_z = parts[0].dt, parts[0].has_z
        for p in parts:
            if not np.isclose(p.dt, dt) or p.has_z != has_z:
                raise ValueError("Windows.concat: parts differ in dt or has_z")
        if len(parts) == 1:
            return parts[0]
        m = max(p.neighbours.shape[1] for p in parts)
        d = parts[0].obs.shape[-1]
        # One allocation, written once part by part (data, then NaN padding): the
        # neighbour array dominates memory and time.
        nb = np.empty((sum(len(p) for p in parts), m, OBS_LEN, d))
        start = 0
        for p in parts:
            mp = p.neighbours.shape[1]
            nb[start:start + len(p), :mp] = p.neighbours
            nb[start:start + len(p), mp:] = np.nan
            start += len(p)
        return Windows(obs=np.concatenate([p.obs for p in parts]), fut=np.concatenate([p.fut for p in parts]),
                       neighbours=nb, window_id=np.concatenate([p.window_id for p in parts]),
                       scene=np.concatenate([p.scene for p in parts]), dt=dt, has_z=has_z)

    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Plain arrays (no objects) for ``np.savez``."""
        out = {prefix + name: getattr(self, name) for name in _FIELDS}
        out[prefix + "window_id"] = out[prefix + "window_id"].astype(str)
        out[prefix + "scene"] = out[prefix + "scene"].astype(str)
        out[prefix + "dt"] = np.float64(self.dt)
        out[prefix + "has_z"] = np.bool_(self.has_z)
        return out

    @classmethod
    def from_arrays(cls, arrays, prefix: str = "") -> "Windows":
        return cls(**{name: np.asarray(arrays[prefix + name]) for name in _FIELDS},
                   dt=float(arrays[prefix + "dt"]), has_z=bool(arrays[prefix + "has_z"]))

    def save(self, path: str | Path) -> None:
        """Write ``.npz`` atomically (:func:`save_npz_atomic`)."""
        save_npz_atomic(path, self.to_arrays())

    @classmethod
    def load(cls, path: str | Path) -> "Windows":
        """The windows saved by :meth:`save`; an unreadable file is a :class:`~medirl.fileio.CorruptFileError`."""
        return read_npz(path, cls.from_arrays)


@dataclass(frozen=True)
class SplitData:
    """The three parts of one split."""

    train: Windows
    """Training windows."""
    val: Windows
    """Validation windows (early stopping)."""
    test: Windows
    """Test windows (every reported number)."""

    def items(self):
        return (("train", self.train), ("val", self.val), ("test", self.test))

    def save(self, path: str | Path, identity: str | None = None, extra: dict[str, np.ndarray] | None = None) -> None:
        """Write the three parts to ``path`` (:func:`save_npz_atomic`), with ``identity``
        (:func:`file_identity`) for a workflow file, and ``extra`` arrays."""
        arrays = {}
        for name, w in self.items():
            arrays.update(w.to_arrays(prefix=f"{name}__"))
        if identity is not None:
            arrays[IDENTITY] = np.str_(identity)
        arrays.update(extra or {})
        save_npz_atomic(path, arrays)

    @classmethod
    def load(cls, path: str | Path, identity: str | None = None) -> "SplitData":
        """The split saved by :meth:`save`; an unreadable file is a :class:`~medirl.fileio.CorruptFileError`,
        and so, with ``identity``, is a file that does not hold it (:func:`identity_problem`)."""
        def read(z) -> "SplitData":
            problem = identity_problem(z, identity) if identity is not None else None
            if problem:
                raise CorruptFileError(path, problem)
            return cls(**{name: Windows.from_arrays(z, prefix=f"{name}__") for name in ("train", "val", "test")})

        return read_npz(path, read)


def identity_problem(npz, identity: str) -> str | None:
    """Why the opened window file ``npz`` is not the file of ``identity`` (:func:`file_identity`), or None."""
    if IDENTITY not in npz.files:
        return f"a window file without its identity (written by another version of medirl), expected the {identity}"
    stored = str(npz[IDENTITY])
    if stored != identity:
        return f"holds the {stored}, not the {identity} (copied or moved from another file?)"
    return None


def window_file_problem(path: str | Path, identity: str) -> str | None:
    """Why the workflow window file ``path`` cannot be used as the file of ``identity``, or None:
    damaged anywhere (:func:`medirl.fileio.npz_problem`, every array's CRC) or another file."""
    problem = npz_problem(path)
    if problem is None:
        with np.load(path, allow_pickle=False) as z:
            problem = identity_problem(z, identity)
    return problem


def read_npz(path: str | Path, read):
    """``read(npz)`` on the opened ``.npz`` file ``path``: a truncated or damaged file (bad zip,
    CRC error, missing array) is a :class:`~medirl.fileio.CorruptFileError` naming it, not a
    bare ``BadZipFile``; a missing file stays a ``FileNotFoundError``."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: no such window file")
    try:
        with np.load(path, allow_pickle=False) as z:
            return read(z)
    except CorruptFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, KeyError, ValueError) as exc:
        raise CorruptFileError(path, f"cannot read the windows ({type(exc).__name__}: {exc})") from exc


def save_npz_atomic(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Compressed ``.npz``, written atomically (:func:`medirl.fileio.atomic_write`).

    Compressed because neighbour arrays are mostly NaN padding; the atomic write
    makes a crash leave either the old file or the new one, never a torn one.
    """
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:  # a file object: np.savez would append .npz to another suffix
            np.savez_compressed(fh, **arrays)

    atomic_write(path, write)
