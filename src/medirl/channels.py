"""The names of the feature channels a variant's network reads (:func:`channel_names`), without torch:
the study's memory estimate counts them before any job starts (:mod:`medirl.footprint`), and
:func:`medirl.features.compute_features` returns them in this order (the group order of
``FeatureConfig.channels``; the groups are described in :mod:`medirl.features`)."""

from __future__ import annotations

from medirl.scene import SCENE_CHANNELS
from medirl.settings import FeatureConfig

__all__ = ["channel_names"]


def channel_names(cfg: FeatureConfig) -> list[str]:
    """Names of the channels :func:`compute_features` returns, in order."""
    names: list[str] = []
    for group in cfg.channels:
        if group == "coords":
            names += [f"coords_{d}" for d in cfg.state_dims]
        elif group == "sam":
            names += [f"sam_r{r}_s{s}" for r in range(len(cfg.sam_ring_edges)) for s in range(cfg.sam_sectors)]
        elif group == "motion":
            names += ["motion_speed", "motion_speed_change", "motion_turn", "motion_align", "motion_turn_dist"]
        elif group == "scene":
            names += list(SCENE_CHANNELS)
        else:
            names += [f"history_ratio_{k}" for k in range(1, 7)]
            names += ["history_min_ratio", "history_max_ratio", "history_stopped", "history_heading_change",
                      "history_gap_ahead", "history_closing", "history_mean_step_x"]
    return names
