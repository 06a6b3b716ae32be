"""What the report reads: the study tables, the training histories, and its scope.

:func:`read_tables` checks ``metrics.csv``/``summary.csv`` (from :mod:`medirl.stats`),
:func:`load_histories` reads the per-run training curves, and :func:`report_scope`
settles which variants, baselines, subsets and (dataset, split) panels the page covers,
in the study's order.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from medirl import stats, study
from medirl.layout import LOSSES_CSV, MODEL_JSON
from medirl.record import LOSS_COLUMNS, read_record
from medirl.report.config import ReportConfig
from medirl.report.published import ETH_UCY_SPLITS
from medirl.settings import PredictConfig
from medirl.variant import resolve_variant

#: Columns of the per-epoch history frame and of the per-run frame of :func:`load_histories`.
HISTORY_COLUMNS = LOSS_COLUMNS + study.RUN_FIELDS
RUN_COLUMNS = study.RUN_FIELDS + ("epochs", "train_seconds")


@dataclass(frozen=True)
class ReportScope:
    """What the report covers, each in the order the page shows it."""

    variants: tuple[str, ...]
    """Variants that ran, in study order (the reference variant first)."""
    methods: tuple[str, ...]
    """The variants, then the baselines that ran."""
    subsets: tuple[str, ...]
    """Subsets that ran: config order, then any others sorted."""
    headline: str
    """Subset drawn in the figures and used for ranking, hypotheses and reproduction."""
    panels: tuple[tuple[str, str], ...]
    """(dataset, split) panels: datasets sorted, ETH/UCY splits in benchmark order."""
    not_applicable: Mapping[tuple[str, str], str]
    """(dataset, variant) -> why that variant was not run there."""
    present: frozenset[str]
    """Every method with a row in summary.csv."""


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


def panels(summary: pd.DataFrame) -> list[tuple[str, str]]:
    """(dataset, split) panels in a stable order: datasets sorted, ETH/UCY splits in benchmark order."""
    pairs = summary[["dataset", "split"]].drop_duplicates().itertuples(index=False)
    rank = {s: i for i, s in enumerate(ETH_UCY_SPLITS)}
    return sorted(((d, s) for d, s in pairs), key=lambda p: (p[0], rank.get(p[1], len(rank)), p[1]))


def report_scope(summary: pd.DataFrame, config: Mapping, cfg: ReportConfig,
                 not_applicable: Iterable = ()) -> ReportScope:
    """The scope of the page from summary.csv and the study config.

    ``config`` is the study config (its ablations give the variants and their order,
    its subsets the subset order); ``not_applicable`` lists the (dataset, variant)
    pairs skipped, as dicts ``{dataset, variant, reason}`` or tuples.
    """
    present = frozenset(summary["method"])
    variants = tuple(v for v in study.variant_order(_ablations(config)) if v in present)
    ran = set(summary["subset"])
    subsets = list(dict.fromkeys(s for s in (config.get("subsets") or {}) if s in ran))
    subsets += sorted(ran - set(subsets))
    if cfg.headline_subset is None:
        # The most test windows make the most informative figures (full when it was run).
        size = summary.groupby("subset")["n_windows"].sum()
        headline = max(subsets, key=lambda x: (size.get(x, 0), -subsets.index(x)))
    else:
        headline = cfg.headline_subset
    if headline not in subsets:
        raise ValueError(f"report.headline_subset: {headline!r} was not run (subsets: {subsets})")
    return ReportScope(variants=variants, methods=variants + tuple(b for b in study.BASELINES if b in present),
                       subsets=tuple(subsets), headline=headline, panels=tuple(panels(summary)),
                       not_applicable=_not_applicable(not_applicable), present=present)


def shared_sampler(config: Mapping) -> PredictConfig:
    """The forecast settings of the study config's ``base`` (the sampler every method shares: draws, K, KDE draws)."""
    return resolve_variant(config.get("base") or {}, {}, where="base").predict


def _ablations(config: Mapping) -> Mapping:
    """The study config's ``ablations``: variant name -> overrides, in config order."""
    ablations = config.get("ablations")
    if not isinstance(ablations, Mapping) or not ablations:
        raise ValueError("config.ablations: expected a non-empty mapping of variant name -> overrides")
    return ablations


def _not_applicable(entries: Iterable) -> dict[tuple[str, str], str]:
    """(dataset, variant) -> reason, from dicts {dataset, variant, reason} or (dataset, variant[, reason]) tuples."""
    out = {}
    for i, e in enumerate(entries):
        if isinstance(e, Mapping):
            if "dataset" not in e or "variant" not in e:
                raise ValueError(f"not_applicable[{i}]: needs keys 'dataset' and 'variant', got {sorted(e)}")
            out[(e["dataset"], e["variant"])] = e.get("reason", "not applicable to this dataset")
        else:
            e = tuple(e)
            if len(e) not in (2, 3):
                raise ValueError(f"not_applicable[{i}]: expected (dataset, variant[, reason]), got {e!r}")
            out[(e[0], e[1])] = e[2] if len(e) == 3 else "not applicable to this dataset"
    return out
