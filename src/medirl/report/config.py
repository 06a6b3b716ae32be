"""The report's settings (config key ``report``) and what a rendering wrote."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from medirl.configuration import check, parse_config


#: The scene figures (PNG file stems; :mod:`medirl.report.scene_figures` draws them) and their captions.
SCENE_FIGURES = {
    "scene_forecasts": ("Test windows over the scene's reference frame: observed path (black), truth (green), "
                        "deterministic forecast (blue, dashed) and the K = 20 samples (orange). Each panel gives the "
                        "window's ADE / FDE and its best-of-20, the per-agent minimum over its own K = 20 samples, "
                        "beside that of the stochastic baseline(s) fitted on the same cell's training windows."),
    "scene_reward": ("The learned state reward R(s) of one of those windows over the lattice cells, in the agent "
                     "frame (metres along the observed heading and to its left), with its observed path, truth and "
                     "deterministic forecast."),
}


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
    scene_figure_split: str | None = None
    """Split whose test windows the scene figures draw (:mod:`medirl.report.scene_figures`), from a
    model kept there (config ``keep_models``); None = no scene figures."""
    scene_figure_variant: str | None = None
    """Variant of the kept model drawn; None = the reference variant (``medirl.study.REFERENCE``)."""
    scene_figure_windows: int = 4
    """Test windows drawn over the scene."""

    def __post_init__(self) -> None:
        check(30 <= self.dpi <= 300, "dpi", f"must lie in [30, 300], got {self.dpi}")
        check(1 <= self.scene_figure_windows <= 12, "scene_figure_windows",
              f"must lie in [1, 12], got {self.scene_figure_windows}")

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
