"""The report's settings (config key ``report``) and what a rendering wrote."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from medirl.configuration import check, parse_config


@dataclass(frozen=True)
class ReportConfig:
    """Settings of the HTML report (config key ``report``)."""

    headline_subset: str | None = None
    """Subset drawn in the figures; None = the subset with the most test windows (ties: config order)."""
    benchmark_subset: str = "full"
    """Subset of the ETH/UCY benchmark table (the benchmark is defined on every test window)."""
    benchmark_dataset: str = "eth_ucy"
    """Dataset name of the ETH/UCY leave-one-scene-out benchmark."""
    dpi: int = 80
    """Resolution of the PNG figures."""

    def __post_init__(self) -> None:
        check(30 <= self.dpi <= 300, "dpi", f"must lie in [30, 300], got {self.dpi}")

    @classmethod
    def from_dict(cls, d: Mapping | None, where: str = "report") -> "ReportConfig":
        """Build from a config mapping; unknown keys or bad values raise ValueError naming ``where.key``."""
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class ReportArtifacts:
    """What :func:`medirl.report.render_report` wrote."""

    html: Path
    """The self-contained report."""
    figures: dict[str, Path]
    """Figure name -> PNG file (the same images are embedded in the HTML)."""
    tables: dict[str, Path]
    """Derived table name -> CSV file."""
