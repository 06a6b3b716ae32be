"""Dataset configuration: everything a loader needs, read from a config entry.

A dataset is described entirely by a mapping (``config/datasets.yaml``, embedded in
the workflow config under ``datasets:``). A new delimited-text dataset is added as a
new entry — files, delimiter, header, which columns hold time (or frame), id, x, y
and optionally z, the unit, the native and target time step — with no code change.
The only format-specific parts are named options: ``windowing`` (``sliding``:
Social-GAN rule; ``tracklet``: one window per 20-sample track) and ``neighbours``
(``same_time``; ``thor_recordings``: THÖR-MAGNI recording blocks, see
``medirl.data.loaders.thor_recording_groups``).

Every config object is a frozen dataclass whose ``from_dict(d, where)`` raises
``ValueError`` naming the offending key (``where`` is the key path, e.g.
``datasets.eth_ucy.format.unit``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

#: Metres per unit for the supported length units (``px`` needs ``pixel_scale``).
UNIT_TO_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def _check_keys(d: Any, where: str, required: set[str], optional: set[str]) -> dict:
    """Validate that ``d`` is a mapping with exactly the allowed keys."""
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
    unknown = set(d) - required - optional
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(required | optional)}")
    missing = required - set(d)
    if missing:
        raise ValueError(f"{where}: missing required key(s) {sorted(missing)}")
    return d


def _positive(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{where}: expected a positive number, got {value!r}")
    return float(value)


def _positive_exactly_when(value: Any, needed: bool, where: str, missing: str, unexpected: str) -> float | None:
    """A positive number that must be given when ``needed`` and must be absent otherwise."""
    if needed:
        if value is None:
            raise ValueError(f"{where}: {missing}")
        return _positive(value, where)
    if value is not None:
        raise ValueError(f"{where}: {unexpected}")
    return None


def _fraction(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
        raise ValueError(f"{where}: expected a fraction in [0, 1), got {value!r}")
    return float(value)


def _str(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def _str_list(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where}: expected a non-empty list of strings, got {value!r}")
    return tuple(_str(v, f"{where}[{i}]") for i, v in enumerate(value))


@dataclass(frozen=True)
class ColumnsConfig:
    """Which input columns hold what: header names (``header: true``) or 0-based indices."""

    id: str | int
    """Track identity (pedestrian id, tracklet id); kept as text."""
    x: str | int
    """x position, in ``format.unit``."""
    y: str | int
    """y position, in ``format.unit``."""
    time: str | int | None = None
    """Time stamp in seconds (exactly one of ``time`` and ``frame``)."""
    frame: str | int | None = None
    """Frame number; seconds = frame × ``format.frame_dt``."""
    z: str | int | None = None
    """Optional height column (THÖR-MAGNI: helmet height); gives 3-D windows."""
    agent: str | int | None = None
    """Optional physical agent column (THÖR-MAGNI ``ag_id``), used by ``neighbours: thor_recordings``."""

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "ColumnsConfig":
        _check_keys(d, where, {"id", "x", "y"}, {"time", "frame", "z", "agent"})
        for key, value in d.items():
            if isinstance(value, bool) or not isinstance(value, (str, int)) or (isinstance(value, int) and value < 0):
                raise ValueError(f"{where}.{key}: expected a column name or a 0-based index, got {value!r}")
        if ("time" in d) == ("frame" in d):
            raise ValueError(f"{where}: give exactly one of 'time' (seconds) and 'frame' (frame number)")
        return cls(**d)

    def selected(self) -> dict[str, str | int]:
        """Role -> column for every column that is set."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass(frozen=True)
class FormatConfig:
    """How to parse one delimited text file into positions in metres on a time grid."""

    columns: ColumnsConfig
    """Column roles."""
    native_dt: float
    """Seconds between consecutive samples of a track in the file."""
    delimiter: str = ","
    """Field separator; ``whitespace`` = any run of blanks/tabs."""
    header: bool = True
    """Whether the first line names the columns."""
    unit: str = "m"
    """Length unit of x, y, z: ``m``, ``cm``, ``mm`` or ``px`` (then ``pixel_scale`` is required)."""
    pixel_scale: float | None = None
    """Metres per pixel when ``unit: px``."""
    frame_dt: float | None = None
    """Seconds per frame number when the time column is ``frame``."""
    target_dt: float = 0.4
    """Seconds per window step; tracks are linearly interpolated onto this grid when it differs from ``native_dt``."""
    max_gap: float | None = None
    """Longest gap (s) interpolated across when resampling; default 1.5 × ``native_dt``."""
    max_speed: float = 10.0
    """Samples reached at more than this speed (m/s) from the previous kept sample are dropped (logged)."""

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "FormatConfig":
        _check_keys(d, where, {"columns", "native_dt"},
                    {"delimiter", "header", "unit", "pixel_scale", "frame_dt", "target_dt", "max_gap", "max_speed"})
        columns = ColumnsConfig.from_dict(d["columns"], f"{where}.columns")
        delimiter = _str(d.get("delimiter", ","), f"{where}.delimiter")
        header = d.get("header", True)
        if not isinstance(header, bool):
            raise ValueError(f"{where}.header: expected true or false, got {header!r}")
        if not header:
            for role, col in columns.selected().items():
                if not isinstance(col, int):
                    raise ValueError(f"{where}.columns.{role}: without a header, columns are 0-based indices, got {col!r}")
        unit = d.get("unit", "m")
        if unit not in (*UNIT_TO_METRES, "px"):
            raise ValueError(f"{where}.unit: expected one of m, cm, mm, px, got {unit!r}")
        pixel_scale = _positive_exactly_when(d.get("pixel_scale"), unit == "px", f"{where}.pixel_scale",
                                             "required (metres per pixel) when unit is px",
                                             "only allowed with unit: px")
        frame_dt = _positive_exactly_when(d.get("frame_dt"), columns.frame is not None, f"{where}.frame_dt",
                                          "required (seconds per frame number) when columns.frame is set",
                                          "only allowed with columns.frame")
        max_gap = d.get("max_gap")
        return cls(
            columns=columns,
            native_dt=_positive(d["native_dt"], f"{where}.native_dt"),
            delimiter=delimiter,
            header=header,
            unit=unit,
            pixel_scale=pixel_scale,
            frame_dt=frame_dt,
            target_dt=_positive(d.get("target_dt", 0.4), f"{where}.target_dt"),
            max_gap=None if max_gap is None else _positive(max_gap, f"{where}.max_gap"),
            max_speed=_positive(d.get("max_speed", 10.0), f"{where}.max_speed"),
        )

    @property
    def metres_per_unit(self) -> float:
        return self.pixel_scale if self.unit == "px" else UNIT_TO_METRES[self.unit]

    @property
    def seconds_per_time_unit(self) -> float:
        return self.frame_dt if self.columns.frame is not None else 1.0

    @property
    def resample(self) -> bool:
        """Resample when native and target steps differ by more than rounding noise."""
        return not math.isclose(self.native_dt, self.target_dt, rel_tol=1e-6)


@dataclass(frozen=True)
class FileEntry:
    """One published file of a dataset: where it lives and its SHA-256 checksum."""

    path: str
    """Path relative to the dataset's ``root`` (same layout in the data dir and the mirror)."""
    url: str
    """Public download URL (pinned to a commit)."""
    sha256: str
    """Hex SHA-256 of the file's bytes."""

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "FileEntry":
        _check_keys(d, where, {"path", "url", "sha256"}, set())
        path = _str(d["path"], f"{where}.path")
        if path.startswith("/") or ".." in path.split("/"):
            raise ValueError(f"{where}.path: must be relative inside the dataset root, got {path!r}")
        sha = _str(d["sha256"], f"{where}.sha256").lower()
        if not re.fullmatch(r"[0-9a-f]{64}", sha):
            raise ValueError(f"{where}.sha256: expected 64 hex digits, got {d['sha256']!r}")
        return cls(path=path, url=_str(d["url"], f"{where}.url"), sha256=sha)


@dataclass(frozen=True)
class SplitSpec:
    """How one named split is formed from the dataset's scenes and parts."""

    kind: str
    """``leave_out`` (test scenes vs all others) or ``random`` (by track, fixed seed)."""
    test_scenes: tuple[str, ...] = ()
    """``leave_out``: scenes whose ``test_part`` file forms the test set."""
    test_part: str = "all"
    """``leave_out``: part read for the test scenes."""
    train_part: str = "train"
    """``leave_out``: part of every other scene read for training."""
    val_part: str = "val"
    """``leave_out``: part of every other scene read for validation."""
    part: str = "all"
    """``random``: part read for every scene."""
    test_fraction: float = 0.3
    """``random``: fraction of tracks that form the test set."""
    val_fraction: float = 0.1
    """``random``: fraction of the remaining (training) tracks carved off for validation."""
    seed: int = 0
    """``random``: split seed (fixed, independent of the run seed)."""

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "SplitSpec":
        if not isinstance(d, dict) or "kind" not in d:
            raise ValueError(f"{where}: expected a mapping with 'kind' (leave_out or random)")
        kind = d["kind"]
        if kind == "leave_out":
            _check_keys(d, where, {"kind", "test_scenes"}, {"test_part", "train_part", "val_part"})
            return cls(kind=kind, test_scenes=_str_list(d["test_scenes"], f"{where}.test_scenes"),
                       test_part=_str(d.get("test_part", "all"), f"{where}.test_part"),
                       train_part=_str(d.get("train_part", "train"), f"{where}.train_part"),
                       val_part=_str(d.get("val_part", "val"), f"{where}.val_part"))
        if kind == "random":
            _check_keys(d, where, {"kind", "seed"}, {"part", "test_fraction", "val_fraction"})
            seed = d["seed"]
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ValueError(f"{where}.seed: expected a non-negative integer, got {seed!r}")
            test_fraction = _fraction(d.get("test_fraction", 0.3), f"{where}.test_fraction")
            if test_fraction == 0:
                raise ValueError(f"{where}.test_fraction: must be > 0")
            return cls(kind=kind, part=_str(d.get("part", "all"), f"{where}.part"), test_fraction=test_fraction,
                       val_fraction=_fraction(d.get("val_fraction", 0.1), f"{where}.val_fraction"), seed=seed)
        raise ValueError(f"{where}.kind: expected leave_out or random, got {kind!r}")

    def parts(self) -> tuple[str, ...]:
        return (self.test_part, self.train_part, self.val_part) if self.kind == "leave_out" else (self.part,)


WINDOWING = ("sliding", "tracklet")
NEIGHBOURS = ("same_time", "thor_recordings")


@dataclass(frozen=True)
class DatasetConfig:
    """One dataset entry (``datasets.<name>``)."""

    name: str
    """Dataset name (the key under ``datasets:``), used in cache paths and window ids."""
    root: str
    """Folder of the dataset inside the data dir and inside the mirror."""
    files: tuple[FileEntry, ...]
    """Every published file to fetch and verify (data files and their licences)."""
    scenes: tuple[str, ...]
    """Scene names; ``{scene}`` in a part pattern is replaced by each."""
    parts: dict[str, str]
    """Part name -> file pattern relative to ``root`` (e.g. ``train: train/{scene}_train.txt``)."""
    format: FormatConfig
    """Parsing, units and timing."""
    splits: dict[str, SplitSpec]
    """Named splits."""
    windowing: str = "sliding"
    """``sliding``: Social-GAN sequences over each file's frame list; ``tracklet``: one window per 20-sample track."""
    min_peds: int = 1
    """``sliding``: a sequence counts when more than this many pedestrians are present in all 20 frames."""
    neighbours: str = "same_time"
    """``same_time``: every other track of the file at the same grid step; ``thor_recordings``: only tracks of the same recording."""
    description: str = ""
    """Free text (citation, licence)."""

    @classmethod
    def from_dict(cls, d: Any, where: str, name: str | None = None) -> "DatasetConfig":
        """Build from a mapping; ``name`` defaults to ``d['name']`` or the last component of ``where``."""
        _check_keys(d, where, {"root", "files", "scenes", "parts", "format", "splits"},
                    {"name", "windowing", "min_peds", "neighbours", "description"})
        name = name or d.get("name") or where.rsplit(".", 1)[-1]
        files = d["files"]
        if not isinstance(files, list) or not files:
            raise ValueError(f"{where}.files: expected a non-empty list of {{path, url, sha256}}")
        files = tuple(FileEntry.from_dict(f, f"{where}.files[{i}]") for i, f in enumerate(files))
        paths = [f.path for f in files]
        if len(set(paths)) != len(paths):
            raise ValueError(f"{where}.files: duplicate paths")
        scenes = _str_list(d["scenes"], f"{where}.scenes")
        parts = d["parts"]
        if not isinstance(parts, dict) or not parts:
            raise ValueError(f"{where}.parts: expected a mapping part name -> file pattern")
        for part, pattern in parts.items():
            _str(pattern, f"{where}.parts.{part}")
            for scene in scenes:
                path = pattern.format(scene=scene)
                if path not in paths:
                    raise ValueError(f"{where}.parts.{part}: file {path!r} (scene {scene}) is not listed in {where}.files")
        splits_d = d["splits"]
        if not isinstance(splits_d, dict) or not splits_d:
            raise ValueError(f"{where}.splits: expected a mapping split name -> split spec")
        splits = {}
        for split_name, spec_d in splits_d.items():
            spec = SplitSpec.from_dict(spec_d, f"{where}.splits.{split_name}")
            for part in spec.parts():
                if part not in parts:
                    raise ValueError(f"{where}.splits.{split_name}: part {part!r} is not defined in {where}.parts")
            for scene in spec.test_scenes:
                if scene not in scenes:
                    raise ValueError(f"{where}.splits.{split_name}.test_scenes: unknown scene {scene!r}")
            splits[split_name] = spec
        windowing = d.get("windowing", "sliding")
        if windowing not in WINDOWING:
            raise ValueError(f"{where}.windowing: expected one of {WINDOWING}, got {windowing!r}")
        neighbours = d.get("neighbours", "same_time")
        if neighbours not in NEIGHBOURS:
            raise ValueError(f"{where}.neighbours: expected one of {NEIGHBOURS}, got {neighbours!r}")
        fmt = FormatConfig.from_dict(d["format"], f"{where}.format")
        if neighbours == "thor_recordings" and (fmt.columns.agent is None or fmt.columns.time is None):
            raise ValueError(f"{where}.neighbours: thor_recordings needs format.columns.agent and format.columns.time")
        min_peds = d.get("min_peds", 1)
        if isinstance(min_peds, bool) or not isinstance(min_peds, int) or min_peds < 0:
            raise ValueError(f"{where}.min_peds: expected a non-negative integer, got {min_peds!r}")
        description = d.get("description", "")
        if not isinstance(description, str):
            raise ValueError(f"{where}.description: expected text")
        return cls(name=_str(name, f"{where}.name"), root=_str(d["root"], f"{where}.root"), files=files,
                   scenes=scenes, parts=dict(parts), format=fmt, splits=splits, windowing=windowing,
                   min_peds=min_peds, neighbours=neighbours, description=description)

    @property
    def has_z(self) -> bool:
        return self.format.columns.z is not None

    def file_entry(self, path: str) -> FileEntry:
        for entry in self.files:
            if entry.path == path:
                return entry
        raise KeyError(path)

    def to_dict(self) -> dict:
        """JSON-able form (used for the cache key)."""
        return dataclasses.asdict(self)


def load_datasets(mapping: Any, where: str = "datasets") -> dict[str, DatasetConfig]:
    """Parse the ``datasets:`` mapping of a config into ``{name: DatasetConfig}``."""
    if not isinstance(mapping, dict) or not mapping:
        raise ValueError(f"{where}: expected a mapping dataset name -> dataset entry")
    return {name: DatasetConfig.from_dict(entry, f"{where}.{name}", name=name) for name, entry in mapping.items()}

