"""What the report reads: the study tables and the training histories.

:func:`read_tables` checks ``metrics.csv``/``summary.csv`` (from :mod:`medirl.aggregate`) and
:func:`load_histories` reads the per-run training curves; what the page covers is
:mod:`medirl.report.scope`'s.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from medirl import aggregate, study
from medirl.layout import LOSSES_CSV, MODEL_JSON
from medirl.record import LOSS_COLUMNS, read_record

#: Columns of the per-epoch history frame and of the per-run frame of :func:`load_histories`.
HISTORY_COLUMNS = LOSS_COLUMNS + study.RUN_FIELDS
RUN_COLUMNS = study.RUN_FIELDS + ("epochs", "train_seconds")


def read_tables(metrics_csv: str | os.PathLike, summary_csv: str | os.PathLike) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``metrics.csv`` and ``summary.csv``; an empty table or a missing column raises ValueError naming it."""
    metrics, summary = pd.read_csv(metrics_csv), pd.read_csv(summary_csv)
    for name, df, need in (("metrics.csv", metrics, aggregate.KEYS),
                           ("summary.csv", summary, aggregate.BLOCK + ("method", "metric", "mean"))):
        missing = sorted(set(need) - set(df.columns))
        if missing or df.empty:
            raise ValueError(f"{name}: empty or missing columns {missing}")
    return metrics, summary


def load_histories(loss_files: Iterable[str | os.PathLike]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training histories and run records.

    ``loss_files`` are runs' per-epoch losses (:meth:`medirl.layout.RunKey.losses_csv`, columns
    :data:`medirl.record.LOSS_COLUMNS`) with the run's record beside each
    (:data:`medirl.layout.MODEL_JSON`). Returns (per-epoch long frame, one row per run with
    ``epochs`` and ``train_seconds``).
    """
    curves, runs = [], []
    for path in map(Path, loss_files):
        key = study.RunKey.from_train_file(path, LOSSES_CSV).as_dict()
        df = pd.read_csv(path)
        if tuple(df.columns) != LOSS_COLUMNS or df.empty:
            raise ValueError(f"{path}: expected columns {','.join(LOSS_COLUMNS)} and at least one row")
        seconds = read_record(path.with_name(MODEL_JSON)).train_seconds
        curves.append(df.assign(**key))
        runs.append({**key, "epochs": int(df["epoch"].max()), "train_seconds": seconds})
    hist = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(columns=list(HISTORY_COLUMNS))
    return hist, pd.DataFrame(runs, columns=list(RUN_COLUMNS))
