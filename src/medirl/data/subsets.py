"""Named data subsets: how many windows of each part a run uses.

Built-ins: ``seed_scale`` (the replication's 100 training and 40 test windows, with
40 validation windows drawn alongside) and ``full`` (every window). Any other size
is a config entry ``{train: 1000, val: 200, test: 500}`` (``null`` = all).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from medirl.configuration import check, parse_config

from .windows import SplitData


@dataclass(frozen=True)
class SubsetConfig:
    """Window counts per part; ``None`` = every window of that part."""

    train: int | None = None
    """Training windows drawn (``None`` = all)."""
    val: int | None = None
    """Validation windows drawn (``None`` = all)."""
    test: int | None = None
    """Test windows drawn (``None`` = all)."""
    name: str = "custom"
    """Subset name (for messages)."""

    def __post_init__(self) -> None:
        for part in ("train", "val", "test"):
            size = getattr(self, part)
            check(size is None or size >= 1, part, f"expected a positive integer or null (all), got {size!r}")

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
    original order.
    """
    out = {}
    for part, windows in split_data.items():
        size = getattr(subset_cfg, part)
        n = len(windows)
        if n == 0:
            raise ValueError(f"subsets.{subset_cfg.name}: the {part} set of the split is empty")
        if size is None or size >= n:
            out[part] = windows
            continue
        rng = np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(part.encode())]))
        out[part] = windows.take(np.sort(rng.choice(n, size=size, replace=False)))
    return SplitData(**out)
