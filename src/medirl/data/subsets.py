"""Named data subsets: how many windows of each part a run uses.

Built-ins: ``seed_scale`` (the replication's 100 training and 40 test windows, with
40 validation windows drawn alongside) and ``full`` (every window). Any other size
is a config entry ``{train: 1000, val: 200, test: 500}`` (``null`` = all).

A subset may be **scored on validation** (``score_on: val``): its draw then holds the
drawn validation windows in the place of the test windows, and no test window of the
split at all, so every method of such a subset (variants and baselines alike) is
forecast and scored on validation windows of the training scenes only. This is the
protocol for every choice of a setting (``config/tune.yaml``): the test windows are
scored once, by a ``score_on: test`` subset, for the table. The same validation windows
also serve early stopping, as they do for every subset: choosing a setting and
choosing an epoch are both model selection, and neither sees a test window.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from medirl.configuration import check, parse_config

from .windows import SplitData


SCORED_ON = ("test", "val")
"""Values of ``score_on`` (:attr:`SubsetConfig.score_on`)."""

@dataclass(frozen=True)
class SubsetConfig:
    """Window counts per part; ``None`` = every window of that part."""

    train: int | None = None
    """Training windows drawn (``None`` = all)."""
    val: int | None = None
    """Validation windows drawn (``None`` = all)."""
    test: int | None = None
    """Test windows drawn (``None`` = all)."""
    score_on: str = "test"
    """Windows every method of the subset is scored on: ``test`` (the split's test windows, for
    the tables) or ``val`` (the drawn validation windows, for choosing settings; module docstring)."""
    name: str = "custom"
    """Subset name (for messages)."""

    def __post_init__(self) -> None:
        for part in ("train", "val", "test"):
            size = getattr(self, part)
            check(size is None or size >= 1, part, f"expected a positive integer or null (all), got {size!r}")
        check(self.score_on in SCORED_ON, "score_on", f"expected one of {list(SCORED_ON)}, got {self.score_on!r}")
        check(self.score_on == "test" or self.test is None, "test",
              "a subset scored on val draws no test windows: leave test out")

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "SubsetConfig":
        """``d`` is a built-in name (``seed_scale``, ``full``) or ``{train, val, test}``; the
        subset's name is the last component of ``where``."""
        name = where.rsplit(".", 1)[-1]
        if isinstance(d, str):
            if d not in BUILTIN:
                raise ValueError(f"{where}: unknown built-in subset {d!r}; built-ins: {sorted(BUILTIN)}")
            return BUILTIN[d]
        if d is None and name in BUILTIN:
            return BUILTIN[name]
        if not isinstance(d, Mapping):
            raise ValueError(f"{where}: expected a mapping {{train, val, test}} or a built-in name, got {d!r}")
        return parse_config(cls, d, where, name=name)


BUILTIN = {
    "seed_scale": SubsetConfig(train=100, val=40, test=40, name="seed_scale"),
    "full": SubsetConfig(name="full"),
}


def select_subset(split_data: SplitData, subset_cfg: SubsetConfig, seed: int) -> SplitData:
    """Draw each part's windows without replacement, reproducibly from ``seed``.

    Each part gets its own stream (``SeedSequence([seed, crc32(part)])``), so the
    draws are independent and a different seed gives a different draw. A size
    larger than the part takes the whole part; the drawn windows keep their
    original order. With ``score_on: val`` the returned ``test`` part is the drawn
    validation windows and the split's test windows are not drawn at all (module
    docstring), so nothing downstream of the draw can forecast or score one.
    """
    out = {}
    for part, windows in split_data.items():
        if part == "test" and subset_cfg.score_on == "val":
            continue
        size = getattr(subset_cfg, part)
        n = len(windows)
        if n == 0:
            raise ValueError(f"subsets.{subset_cfg.name}: the {part} set of the split is empty")
        if size is None or size >= n:
            out[part] = windows
            continue
        rng = np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(part.encode())]))
        out[part] = windows.take(np.sort(rng.choice(n, size=size, replace=False)))
    if subset_cfg.score_on == "val":
        out["test"] = out["val"]
    return SplitData(**out)
