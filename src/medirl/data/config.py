"""Dataset configuration: everything a loader needs, read from a config entry.

A dataset is described entirely by a mapping (``config/datasets.yaml``, embedded in
the workflow config under ``datasets:``). A new delimited-text dataset is added as a
new entry — files, delimiter, header, which columns hold time (or frame), id, x, y
and optionally z, the unit, the native and target time step — with no code change.
The only format-specific parts are named options: ``windowing`` (``sliding``:
Social-GAN rule; ``tracklet``: one window per 20-sample track) and ``neighbours``
(``same_time``; ``thor_recordings``: THÖR-MAGNI recording blocks, see
``medirl.data.loaders.thor_recording_groups``).

Every config object is a frozen dataclass parsed by
:func:`medirl.configuration.parse_config`; ``DatasetConfig.from_dict(d, where)``
raises ``ValueError`` naming the offending key path (``where`` is the path of the
entry, e.g. ``datasets.eth_ucy``, so a bad unit reads
``datasets.eth_ucy.format.unit: ...``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any, Literal, Mapping

from medirl.configuration import check, parse_config

#: Metres per unit for the supported length units (``px`` needs ``pixel_scale``).
UNIT_TO_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}

Column = str | int
"""A column: its header name (``header: true``) or its 0-based index."""


def _check_nonempty(obj: Any, *names: str) -> None:
    """Each named field (text, list or mapping) is non-empty, and so is every text in a named list."""
    for name in names:
        value = getattr(obj, name)
        check(len(value) > 0, name, "must not be empty")
        for i, item in enumerate(value if isinstance(value, tuple) else ()):
            check(item != "", f"{name}[{i}]", "expected a non-empty string")


def _check_positive(obj: Any, *names: str) -> None:
    """Each named number field that is set is > 0."""
    for name in names:
        value = getattr(obj, name)
        check(value is None or value > 0, name, f"expected a positive number, got {value!r}")


def _check_inside(obj: Any, name: str, where: str) -> None:
    """Field ``name`` is a relative path that stays inside ``where`` (no absolute path, no ``..``):
    a config must not read outside the mirror or write outside the data dir."""
    value = getattr(obj, name)
    parts = value.replace("\\", "/").split("/")
    check(not value.startswith(("/", "\\", "~")) and re.match(r"[A-Za-z]:[\\\\/]", value) is None and ".." not in parts,
          name, f"must be a relative path inside {where} (no absolute path, no '..'), got {value!r}")


def _check_given_exactly_when(obj: Any, name: str, needed: bool, missing: str, unexpected: str) -> None:
    """Optional field ``name`` must be set when ``needed`` and left out otherwise."""
    given = getattr(obj, name) is not None
    check(given or not needed, name, missing)
    check(needed or not given, name, unexpected)


@dataclass(frozen=True)
class ColumnsConfig:
    """Which input columns hold what: header names (``header: true``) or 0-based indices."""

    id: Column
    """Track identity (pedestrian id, tracklet id); kept as text."""
    x: Column
    """x position, in ``format.unit``."""
    y: Column
    """y position, in ``format.unit``."""
    time: Column | None = None
    """Time stamp in seconds (exactly one of ``time`` and ``frame``)."""
    frame: Column | None = None
    """Frame number; seconds = frame × ``format.frame_dt``."""
    z: Column | None = None
    """Optional height column (THÖR-MAGNI: helmet height); gives 3-D windows."""
    agent: Column | None = None
    """Optional physical agent column (THÖR-MAGNI ``ag_id``), used by ``neighbours: thor_recordings``."""

    def __post_init__(self) -> None:
        for role, col in self.selected().items():
            check(isinstance(col, str) or col >= 0, role, f"expected a column name or a 0-based index, got {col!r}")
        check((self.time is None) != (self.frame is None), "",
              "give exactly one of 'time' (seconds) and 'frame' (frame number)")

    def selected(self) -> dict[str, Column]:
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
    unit: Literal["m", "cm", "mm", "px"] = "m"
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

    def __post_init__(self) -> None:
        _check_nonempty(self, "delimiter")
        if not self.header:
            for role, col in self.columns.selected().items():
                check(isinstance(col, int), f"columns.{role}",
                      f"without a header, columns are 0-based indices, got {col!r}")
        _check_given_exactly_when(self, "pixel_scale", self.unit == "px",
                                  "required (metres per pixel) when unit is px", "only allowed with unit: px")
        _check_given_exactly_when(self, "frame_dt", self.columns.frame is not None,
                                  "required (seconds per frame number) when columns.frame is set",
                                  "only allowed with columns.frame")
        _check_positive(self, "native_dt", "pixel_scale", "frame_dt", "target_dt", "max_gap", "max_speed")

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
    """Hex SHA-256 of the file's bytes (stored lower-case)."""

    def __post_init__(self) -> None:
        _check_nonempty(self, "path", "url")
        _check_inside(self, "path", "the dataset root")
        check(re.fullmatch(r"[0-9a-fA-F]{64}", self.sha256) is not None, "sha256",
              f"expected 64 hex digits, got {self.sha256!r}")
        object.__setattr__(self, "sha256", self.sha256.lower())  # checksums compare as text


PIXEL_ORDERS = ("row_col", "col_row")
"""How ``H^-1 @ [x, y, 1]`` reads on a scene mask (:mod:`medirl.scene`)."""


@dataclass(frozen=True)
class SceneMapConfig:
    """One scene's map: files under the scene context's ``root``."""

    mask: str
    """8-bit grey PNG, non-zero = walkable, 0 = not walkable."""
    homography: str
    """Text file with the 3 × 3 pixel -> world matrix (whitespace-separated rows)."""
    pixel_order: str
    """How ``H^-1 @ [x, y, 1]`` reads on the mask: ``row_col`` or ``col_row``."""
    reference: str | None = None
    """Optional RGB frame of the scene, for figures (its pixel size may differ from the mask's)."""

    def __post_init__(self) -> None:
        check(self.pixel_order in PIXEL_ORDERS, "pixel_order", f"allowed {list(PIXEL_ORDERS)}, got {self.pixel_order!r}")

    def paths(self) -> dict[str, str]:
        """Field -> file path of every file this map names."""
        named = {"mask": self.mask, "homography": self.homography, "reference": self.reference}
        return {k: v for k, v in named.items() if v is not None}


@dataclass(frozen=True)
class SceneContextConfig:
    """Scene maps of a dataset (``datasets.<name>.scene_context``): fetched and verified like
    its trajectories, from their own folder ``root`` of the data dir and the mirror."""

    root: str
    """Folder of the scene files inside the data dir and inside the mirror."""
    files: tuple[FileEntry, ...]
    """Every published scene file (paths relative to ``root``) with URL and SHA-256."""
    maps: dict[str, SceneMapConfig]
    """Map name -> its files."""
    scene_of: dict[str, str | None]
    """Every scene of the dataset (trajectory file stem) -> its map name, or null for a scene
    without a map (its windows get the "unknown" scene channels)."""

    def __post_init__(self) -> None:
        _check_nonempty(self, "root", "files", "maps")
        _check_inside(self, "root", "the data dir and the mirror")
        paths = {f.path for f in self.files}
        for name, scene_map in self.maps.items():
            for field, path in scene_map.paths().items():
                check(path in paths, f"maps.{name}.{field}", f"file {path!r} is not listed in files")
        for scene, name in self.scene_of.items():
            check(name is None or name in self.maps, f"scene_of.{scene}",
                  f"no map named {name!r} (maps: {sorted(self.maps)})")


@dataclass(frozen=True)
class LeaveOutSplit:
    """``kind: leave_out``: the test scenes' ``test_part`` is the test set; every other
    scene gives the training set and, by ``val_part`` or ``val_fraction``, the validation set."""

    kind: Literal["leave_out"]
    """Split kind."""
    test_scenes: tuple[str, ...]
    """Scenes whose ``test_part`` file forms the test set."""
    test_part: str = "all"
    """Part read for the test scenes."""
    train_part: str = "train"
    """Part of every other scene read for training."""
    val_part: str | None = None
    """Part of every other scene read for validation; ``val`` unless ``val_fraction`` is given."""
    val_fraction: float | None = None
    """Instead of ``val_part``: this fraction of the tracks (pedestrian id per file) of the
    training part is carved off for validation, so no pedestrian is in both (``medirl.data.splits``)."""
    val_seed: int | None = None
    """Seed of the ``val_fraction`` draw (required with it; fixed, independent of the run seed)."""
    val_scenes: tuple[str, ...] = ()
    """Leave-one-scene-out validation: these scenes (not test scenes) are held out of training
    and their ``val_part`` alone is the validation set, so a choice made on validation is
    judged on a scene the model never saw, as the test is. Empty: every training scene
    gives its ``val_part`` (or its carved tracks)."""

    def __post_init__(self) -> None:
        _check_nonempty(self, "test_scenes", "test_part", "train_part")
        carved = self.val_fraction is not None
        check(not (carved and self.val_scenes), "val_scenes", "give val_scenes or val_fraction, not both")
        for i, scene in enumerate(self.val_scenes):
            check(scene not in self.test_scenes, f"val_scenes[{i}]", f"{scene!r} is a test scene")
        check(len(set(self.val_scenes)) == len(self.val_scenes), "val_scenes", "duplicate scenes")
        check(not (carved and self.val_part is not None), "val_part", "give val_part or val_fraction, not both")
        check(not carved or 0 < self.val_fraction < 1, "val_fraction",
              f"expected a fraction in (0, 1), got {self.val_fraction!r}")
        _check_given_exactly_when(self, "val_seed", carved, "required with val_fraction",
                                  "only allowed with val_fraction")
        check(self.val_seed is None or self.val_seed >= 0, "val_seed",
              f"expected a non-negative integer, got {self.val_seed!r}")
        if not carved and self.val_part is None:
            object.__setattr__(self, "val_part", "val")  # the default part, resolved once here
        _check_nonempty(self, *(["val_part"] if self.val_part is not None else []))

    def training_scenes(self, scenes: tuple[str, ...]) -> list[str]:
        """The scenes of ``scenes`` that train: neither test nor held-out validation scenes."""
        return [s for s in scenes if s not in self.test_scenes and s not in self.val_scenes]

    def part_fields(self) -> dict[str, str]:
        """Field name -> part name for every part this split reads."""
        fields = {"test_part": self.test_part, "train_part": self.train_part, "val_part": self.val_part}
        return {k: v for k, v in fields.items() if v is not None}


@dataclass(frozen=True)
class RandomSplit:
    """``kind: random``: the tracks of every scene's ``part`` are shuffled with ``seed`` and dealt
    out to test, validation and training (``medirl.data.splits``)."""

    kind: Literal["random"]
    """Split kind."""
    seed: int
    """Split seed (fixed, independent of the run seed)."""
    part: str = "all"
    """Part read for every scene."""
    test_fraction: float = 0.3
    """Fraction of tracks that form the test set."""
    val_fraction: float = 0.1
    """Fraction of the remaining (training) tracks carved off for validation."""

    test_scenes = ()
    """Every scene gives test tracks; none is held out whole."""
    val_scenes = ()
    """Every scene gives validation tracks; none is held out whole."""

    def __post_init__(self) -> None:
        check(self.seed >= 0, "seed", f"expected a non-negative integer, got {self.seed!r}")
        _check_nonempty(self, "part")
        check(0 < self.test_fraction < 1, "test_fraction", f"expected a fraction in (0, 1), got {self.test_fraction!r}")
        check(0 <= self.val_fraction < 1, "val_fraction", f"expected a fraction in [0, 1), got {self.val_fraction!r}")

    def part_fields(self) -> dict[str, str]:
        """Field name -> part name for every part this split reads."""
        return {"part": self.part}


SplitSpec = LeaveOutSplit | RandomSplit
"""How one named split is formed from the dataset's scenes and parts (told apart by ``kind``)."""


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
    windowing: Literal["sliding", "tracklet"] = "sliding"
    """``sliding``: Social-GAN sequences over each file's frame list; ``tracklet``: one window per 20-sample track."""
    min_peds: int = 1
    """``sliding``: a sequence counts when more than this many pedestrians are present in all 20 frames."""
    neighbours: Literal["same_time", "thor_recordings"] = "same_time"
    """``same_time``: every other track of the file at the same grid step; ``thor_recordings``: only tracks of the same recording."""
    scene_context: SceneContextConfig | None = None
    """Scene maps (walkable area) for the ``scene`` feature channels; None = the dataset has none."""
    description: str = ""
    """Free text (citation, licence)."""

    def __post_init__(self) -> None:
        _check_nonempty(self, "name", "root", "files", "scenes", "parts", "splits")
        _check_inside(self, "root", "the data dir and the mirror")
        if self.scene_context is not None:
            missing = sorted(set(self.scenes) - set(self.scene_context.scene_of))
            unknown = sorted(set(self.scene_context.scene_of) - set(self.scenes))
            check(not missing, "scene_context.scene_of", f"scenes without an entry (map name or null): {missing}")
            check(not unknown, "scene_context.scene_of", f"not scenes of this dataset: {unknown}")
        paths = [f.path for f in self.files]
        check(len(set(paths)) == len(paths), "files", "duplicate paths")
        for part, pattern in self.parts.items():
            for scene in self.scenes:
                try:
                    path = pattern.format(scene=scene)
                except (KeyError, IndexError, ValueError) as err:
                    raise ValueError(f"parts.{part}: bad pattern {pattern!r} ({err!r}); only {{scene}} is replaced")
                check(path in paths, f"parts.{part}", f"file {path!r} (scene {scene}) is not listed in files")
        for split_name, spec in self.splits.items():
            for field, part in spec.part_fields().items():
                check(part in self.parts, f"splits.{split_name}.{field}",
                      f"part {part!r} is not defined in parts ({sorted(self.parts)})")
            for field in ("test_scenes", "val_scenes"):
                for scene in getattr(spec, field):
                    check(scene in self.scenes, f"splits.{split_name}.{field}", f"unknown scene {scene!r}")
            if isinstance(spec, LeaveOutSplit):
                check(bool(spec.training_scenes(self.scenes)), f"splits.{split_name}", "no scene is left for training")
        check(self.min_peds >= 0, "min_peds", f"expected a non-negative integer, got {self.min_peds!r}")
        check(self.neighbours != "thor_recordings"
              or (self.format.columns.agent is not None and self.format.columns.time is not None),
              "neighbours", "thor_recordings needs format.columns.agent and format.columns.time")

    @classmethod
    def from_dict(cls, d: Any, where: str, name: str | None = None) -> "DatasetConfig":
        """Build from a mapping; ``name`` defaults to ``d['name']`` or the last component of ``where``."""
        if isinstance(d, Mapping):
            d = {**d, "name": name or d.get("name") or where.rsplit(".", 1)[-1]}
        return parse_config(cls, d, where)

    @property
    def has_z(self) -> bool:
        return self.format.columns.z is not None

    def file_sets(self) -> list[tuple[str, tuple[FileEntry, ...]]]:
        """``(folder in the data dir, files)`` of every published file set: the trajectories
        under ``root``, then the scene maps under ``scene_context.root`` (when there are any)."""
        sets = [(self.root, self.files)]
        if self.scene_context is not None:
            sets.append((self.scene_context.root, self.scene_context.files))
        return sets

    def checksums(self) -> dict[str, str]:
        """Path relative to the data dir -> SHA-256 of every published file (:meth:`file_sets`)."""
        return {f"{root}/{f.path}": f.sha256 for root, files in self.file_sets() for f in files}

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
