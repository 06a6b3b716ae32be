"""Where a method wins and loses: each test window's conditions, and the errors per condition.

Three conditions of a window, from its observed past and, for the speed change, its future
(they describe the window, they feed no forecast):

- **crowd density**: the neighbours within :data:`DENSITY_RADIUS` of the pedestrian at the last
  observed frame;
- **observed speed**: the last observed step's length over the time step (m/s);
- **speed change**: the mean speed over the last :data:`LATE_STEPS` future steps minus the
  observed speed (m/s): *decelerating* below ``-CHANGE_THRESHOLD``, *accelerating* above
  ``CHANGE_THRESHOLD``, *steady* between (a pedestrian who stops within the horizon decelerates).

:func:`condition_table` gives each method's mean ADE and FDE per condition bin, per split and
pooled over a dataset's splits (split ``all``), from the per-window error files, so that every
bin compares the methods on the same windows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from medirl.data.windows import Windows

__all__ = ["DENSITY_RADIUS", "LATE_STEPS", "CHANGE_THRESHOLD", "FACTORS", "window_conditions", "condition_table",
           "pooled_conditions", "TABLE_COLUMNS", "study_conditions", "ConditionPanel", "condition_panels"]

DENSITY_RADIUS = 2.0
"""Metres around the pedestrian within which a neighbour counts toward the crowd density."""
LATE_STEPS = 4
"""Future steps (of 12) whose mean speed is compared with the observed speed."""
CHANGE_THRESHOLD = 0.2
"""Speed change (m/s) beyond which a window is decelerating or accelerating."""

#: Factor -> (its column, bin edges, bin labels, what the column is); the bins are left-closed.
FACTORS = {
    "density": ("density", [0, 1, 3, 6, np.inf], ["0", "1–2", "3–5", "6+"],
                f"neighbours within {DENSITY_RADIUS:g} m at the last observed frame"),
    "speed": ("speed", [0, 0.5, 1.0, 1.5, np.inf], ["< 0.5", "0.5–1.0", "1.0–1.5", "≥ 1.5"],
              "observed speed (m/s)"),
    "speed_change": ("speed_change", [-np.inf, -CHANGE_THRESHOLD, CHANGE_THRESHOLD, np.inf],
                     ["decelerating", "steady", "accelerating"],
                     f"mean speed of the last {LATE_STEPS} future steps minus the observed speed "
                     f"(±{CHANGE_THRESHOLD:g} m/s)"),
}


def window_conditions(windows: Windows) -> pd.DataFrame:
    """One row per window: ``window_id``, ``density``, ``speed`` and ``speed_change`` (module docstring)."""
    last = windows.obs[:, -1, :2]
    neighbours = windows.neighbours[:, :, -1, :2]  # (N, M, 2), NaN where a neighbour is absent
    distance = np.linalg.norm(neighbours - last[:, None, :], axis=-1)
    with np.errstate(invalid="ignore"):
        density = np.sum(distance <= DENSITY_RADIUS, axis=1)  # NaN compares False: absent neighbours do not count
    speed = np.linalg.norm(windows.obs[:, -1, :2] - windows.obs[:, -2, :2], axis=-1) / windows.dt
    path = np.concatenate([windows.obs[:, -1:, :2], windows.fut[:, :, :2]], axis=1)
    future_speed = np.linalg.norm(np.diff(path, axis=1), axis=-1) / windows.dt
    change = future_speed[:, -LATE_STEPS:].mean(axis=1) - speed
    return pd.DataFrame({"window_id": windows.window_id, "density": density.astype(int), "speed": speed,
                         "speed_change": change})


#: The columns of :func:`condition_table`.
TABLE_COLUMNS = ["dataset", "split", "method", "factor", "bin", "n_windows", "ade", "fde"]


def condition_table(per_window: pd.DataFrame, conditions: pd.DataFrame) -> pd.DataFrame:
    """Mean ADE and FDE per (dataset, split, method, factor, bin), with the windows in the bin.

    ``per_window``: rows ``dataset, split, method, seed, window_id, ade, fde`` (the per-window
    files of one subset); ``conditions``: :func:`window_conditions` rows with ``dataset, split``.
    Besides each split, split ``all`` pools a dataset's splits. Bins without a window are left out.
    """
    merged = per_window.merge(conditions, on=["dataset", "split", "window_id"], how="inner", validate="many_to_one")
    several = merged.groupby("dataset")["split"].transform("nunique") > 1
    rows = []
    for frame in (merged, merged[several].assign(split="all")):
        for factor, (column, edges, labels, _) in FACTORS.items():
            binned = frame.assign(factor=factor, bin=pd.cut(frame[column], edges, labels=labels, right=False))
            grouped = binned.groupby(["dataset", "split", "method", "factor", "bin"], observed=True, sort=False)
            rows.append(grouped.agg(n_windows=("window_id", "nunique"), ade=("ade", "mean"),
                                    fde=("fde", "mean")).reset_index())
    table = pd.concat(rows, ignore_index=True)
    table["bin"] = table["bin"].astype(str)
    return table[TABLE_COLUMNS]


def pooled_conditions(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of :func:`condition_table` that cover a whole dataset: split ``all``, or the one split
    of a dataset that has one."""
    if table.empty:
        return table
    several = table.groupby("dataset")["split"].transform(lambda s: (s == "all").any())
    return table[(table["split"] == "all") | ~several].reset_index(drop=True)


def study_conditions(per_window: pd.DataFrame, test_windows: Mapping[tuple[str, str], Sequence[Windows]]) -> pd.DataFrame:
    """:func:`condition_table` of ``per_window`` (one subset's per-window errors) on the test windows
    of its cells (``(dataset, split)`` -> each seed's test windows); empty (:data:`TABLE_COLUMNS`)
    where there are none."""
    parts = [window_conditions(w).assign(dataset=dataset, split=split)
             for (dataset, split), windows in test_windows.items() for w in windows]
    if not parts or per_window.empty:
        return pd.DataFrame(columns=TABLE_COLUMNS)
    conditions = pd.concat(parts, ignore_index=True).drop_duplicates(["dataset", "split", "window_id"])
    return condition_table(per_window, conditions)


@dataclass(frozen=True)
class ConditionPanel:
    """One dataset's (its splits pooled) errors by one factor's bins, as the report and the markdown show them."""

    dataset: str
    factor: str
    """A key of :data:`FACTORS`."""
    meaning: str
    """What the factor's column is."""
    bins: tuple[str, ...]
    """The factor's bins that hold windows, in order."""
    windows: tuple[int, ...]
    """Windows in each bin."""
    errors: Mapping[str, Mapping[str, tuple[float, float]]]
    """Method -> bin -> (ADE, FDE), methods in the table's order."""


def condition_panels(table: pd.DataFrame) -> list[ConditionPanel]:
    """The :func:`pooled_conditions` of ``table``, one panel per dataset and factor."""
    shown, panels = pooled_conditions(table), []
    for dataset in dict.fromkeys(shown["dataset"]):
        for factor, (_, _, labels, meaning) in FACTORS.items():
            g = shown[(shown["dataset"] == dataset) & (shown["factor"] == factor)]
            bins = tuple(b for b in labels if b in set(g["bin"]))
            windows = g.groupby("bin")["n_windows"].max()
            errors = {method: {r["bin"]: (r["ade"], r["fde"]) for r in rows.to_dict("records")}
                      for method, rows in g.groupby("method", sort=False)}
            panels.append(ConditionPanel(dataset, factor, meaning, bins, tuple(int(windows[b]) for b in bins), errors))
    return panels
