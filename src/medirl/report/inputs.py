"""What the report reads: the study tables and the training histories.

:func:`read_tables` checks ``metrics.csv``/``summary.csv`` (from :mod:`medirl.stats`) and
:func:`load_histories` reads the per-run training curves; what the page covers is
:mod:`medirl.report.scope`'s.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from medirl import stats, study

#: Columns of the per-epoch history frame and of the per-run frame of :func:`load_histories`.
HISTORY_COLUMNS = ("epoch", "train_loss", "val_loss") + study.RUN_FIELDS
RUN_COLUMNS = study.RUN_FIELDS + ("epochs", "train_seconds")


def read_tables(metrics_csv: str | os.PathLike, summary_csv: str | os.PathLike) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``metrics.csv`` and ``summary.csv``; an empty table or a missing column raises ValueError naming it."""
    metrics, summary = pd.read_csv(metrics_csv), pd.read_csv(summary_csv)
    for name, df, need in (("metrics.csv", metrics, stats.KEYS),
                           ("summary.csv", summary, stats.BLOCK + ("method", "metric", "mean"))):
        missing = sorted(set(need) - set(df.columns))
        if missing or df.empty:
            raise ValueError(f"{name}: empty or missing columns {missing}")
    return metrics, summary


def load_histories(loss_files: Iterable[str | os.PathLike]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training histories and run metadata.

    ``loss_files`` are ``.../{dataset}/{split}/{subset}/{variant}/seed{seed}/losses.csv``
    (columns ``epoch, train_loss, val_loss``) with ``model.json`` beside each (key
    ``train_seconds``). Returns (per-epoch long frame, one row per run with
    ``epochs`` and ``train_seconds``).
    """
    curves, runs = [], []
    for path in map(Path, loss_files):
        key = study.RunKey.from_train_file(path, "losses.csv").as_dict()
        df = pd.read_csv(path)
        if list(df.columns) != ["epoch", "train_loss", "val_loss"] or df.empty:
            raise ValueError(f"{path}: expected columns epoch,train_loss,val_loss and at least one row")
        meta_path = path.with_name("model.json")
        try:
            meta = json.loads(meta_path.read_text())
            seconds = float(meta["train_seconds"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{meta_path}: needs a numeric 'train_seconds' ({exc!r})") from None
        curves.append(df.assign(**key))
        runs.append({**key, "epochs": int(df["epoch"].max()), "train_seconds": seconds})
    hist = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(columns=list(HISTORY_COLUMNS))
    return hist, pd.DataFrame(runs, columns=list(RUN_COLUMNS))
