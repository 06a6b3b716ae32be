"""What the report reads: the study tables and the training histories.

:func:`read_tables` checks ``metrics.csv``/``summary.csv`` (from :mod:`medirl.aggregate`) and
:func:`load_histories` reads the per-run training curves; what the page covers is
:mod:`medirl.report.scope`'s.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from medirl import aggregate, study
from medirl.blend import BlendFit
from medirl.choice import DeterministicChoice
from medirl.layout import LOSSES_CSV, MODEL_JSON
from medirl.record import LOSS_COLUMNS, read_losses, read_record

#: A run's fitted blend (``cv_blend: fit``) in the per-run frame: the weight, the validation ADE at it and
#: at 0 (the policy alone), and the validation windows it was fitted on.
FIT_COLUMNS = ("cv_blend", "cv_blend_val_ade", "cv_blend_val_ade_policy", "cv_blend_n_val")


#: The entry whose network gave a run's deterministic forecast (``deterministic_from``, :mod:`medirl.choice`; the
#: run's own where its validation windows chose it), NaN for a run that chose among no networks.
CHOICE_COLUMN = "deterministic_network"


def choice_column(choice: DeterministicChoice | None) -> dict:
    """:data:`CHOICE_COLUMN` of a run's choice (NaN for a run without one)."""
    return {CHOICE_COLUMN: math.nan if choice is None else choice.chosen}


def fit_columns(fit: BlendFit | None) -> dict:
    """:data:`FIT_COLUMNS` of a run's fit (NaN for a run without one)."""
    if fit is None:
        return dict.fromkeys(FIT_COLUMNS, math.nan)
    return dict(zip(FIT_COLUMNS, (fit.weight, fit.val_ade[fit.grid.index(fit.weight)], fit.val_ade[fit.grid.index(0.0)], fit.n_val)))

#: Columns of the per-epoch history frame and of the per-run frame of :func:`load_histories`: the
#: fitted blend's columns are NaN for a run that fitted none (:attr:`medirl.record.RunRecord.cv_blend_fit`).
HISTORY_COLUMNS = LOSS_COLUMNS + study.RUN_FIELDS
RUN_COLUMNS = study.RUN_FIELDS + ("epochs", "train_seconds") + FIT_COLUMNS + (CHOICE_COLUMN,)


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
    ``epochs``, ``train_seconds`` (NaN for a run that forecasts with another run's network,
    :attr:`~medirl.record.RunRecord.trained_by`), the fitted blend's :data:`FIT_COLUMNS` and :data:`CHOICE_COLUMN`).
    """
    curves, runs = [], []
    for path in map(Path, loss_files):
        key = study.RunKey.from_train_file(path, LOSSES_CSV).as_dict()
        df = read_losses(path)
        record = read_record(path.with_name(MODEL_JSON))
        curves.append(df.assign(**key))
        # A forecast-only entry's run trained nothing (its network is record.trained_by's): no training time.
        train_seconds = math.nan if record.trained_by is not None else record.train_seconds
        runs.append({**key, "epochs": int(df["epoch"].max()), "train_seconds": train_seconds,
                     **fit_columns(record.cv_blend_fit), **choice_column(record.deterministic_choice)})
    hist = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(columns=list(HISTORY_COLUMNS))
    return hist, pd.DataFrame(runs, columns=list(RUN_COLUMNS))
