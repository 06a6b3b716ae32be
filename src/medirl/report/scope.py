"""What the page covers: the study's runs, in the study's order.

The :class:`~medirl.study.Study` says which variants, baselines, subsets and splits there
are, which (dataset, variant) cells are not applicable and which variant is the
reference; ``summary.csv`` says which of them ran. :func:`study_rows` keeps the rows of
a table that belong to the study, and :func:`report_scope` settles the page's scope.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import pandas as pd
import yaml

from medirl.baselines import BaselineSpec
from medirl.report.config import ReportConfig
from medirl.report.published import ETH_UCY_SPLITS, clustered_baselines, sampled_baselines
from medirl.study import Study


@dataclass(frozen=True)
class ReportScope:
    """What the report covers, each in the order the page shows it."""

    variants: tuple[str, ...]
    """Variants that ran, in study order (the reference variant first)."""
    baseline_specs: Mapping[str, BaselineSpec]
    """Baselines that ran -> their entries (the study's, config ``baselines``), in study order."""
    subsets: tuple[str, ...]
    """Subsets that ran, in study order."""
    headline: str
    """Subset drawn in the figures and used for ranking, hypotheses and reproduction."""
    panels: tuple[tuple[str, str], ...]
    """(dataset, split) panels: datasets sorted, ETH/UCY splits in benchmark order."""
    not_applicable: Mapping[tuple[str, str], str]
    """(dataset, variant) -> why that variant was not run there (:attr:`medirl.study.Study.not_applicable`)."""
    present: frozenset[str]
    """Every method with a row in summary.csv."""
    reference: str
    """The variant every ablation is compared with (:attr:`medirl.study.Study.reference`)."""
    references: tuple[str, ...]
    """The methods every other method is compared with that ran (:attr:`medirl.study.Study.references`)."""
    parents: Mapping[str, str] = field(default_factory=dict)
    """Variant that ran -> the entry it ``extends`` (:attr:`medirl.study.Study.parents`), in study order."""
    changes: Mapping[str, str] = field(default_factory=dict)
    """Each of those variants -> the settings it changes in its parent, in YAML words (``mirror: false``)."""

    @property
    def baselines(self) -> tuple[str, ...]:
        """Baselines that ran, in study order."""
        return tuple(self.baseline_specs)

    @property
    def sampled_baselines(self) -> tuple[str, ...]:
        """Of those, the ones with sampled forecasts (best-of-K and KDE-NLL rows)."""
        return sampled_baselines(self.baseline_specs)

    @property
    def clustered_baselines(self) -> tuple[str, ...]:
        """Of those, the ones whose K forecasts are the shared reduction of their draws (clustered best-of-K rows)."""
        return clustered_baselines(self.baseline_specs)

    @property
    def methods(self) -> tuple[str, ...]:
        """The variants, then the baselines."""
        return self.variants + self.baselines


def study_rows(table: pd.DataFrame, study: Study) -> pd.DataFrame:
    """The rows of ``table`` (``metrics.csv`` or ``summary.csv``) that belong to ``study``: a
    (dataset, split), subset and method of its grid (tables of a larger study can be reported
    for a part of it)."""
    cells = pd.MultiIndex.from_frame(table[["dataset", "split"]])
    keep = (cells.isin(list(study.splits)) & table["subset"].isin(list(study.subsets))
            & table["method"].isin(study.method_order))
    return table[keep]


def panels(summary: pd.DataFrame) -> list[tuple[str, str]]:
    """(dataset, split) panels in a stable order: datasets sorted, ETH/UCY splits in benchmark order."""
    pairs = summary[["dataset", "split"]].drop_duplicates().itertuples(index=False)
    rank = {s: i for i, s in enumerate(ETH_UCY_SPLITS)}
    return sorted(((d, s) for d, s in pairs), key=lambda p: (p[0], rank.get(p[1], len(rank)), p[1]))


def report_scope(summary: pd.DataFrame, study: Study, cfg: ReportConfig) -> ReportScope:
    """The scope of the page: the methods, subsets and panels of ``study`` that have rows in
    ``summary`` (the study's rows, :func:`study_rows`), in the study's order, and the headline subset."""
    present = frozenset(summary["method"])
    variants = tuple(v for v in study.variant_order if v in present)
    ran = set(summary["subset"])
    subsets = [s for s in study.subsets if s in ran]
    if not subsets:
        raise ValueError(f"summary.csv: no rows of the study's subsets {list(study.subsets)}")
    if cfg.headline_subset is None:
        # The most test windows make the most informative figures (full when it was run).
        size = summary.groupby("subset")["n_windows"].sum()
        headline = max(subsets, key=lambda x: (size.get(x, 0), -subsets.index(x)))
    else:
        headline = cfg.headline_subset
    if headline not in subsets:
        raise ValueError(f"report.headline_subset: {headline!r} was not run (subsets: {subsets})")
    ran = {b: spec for b, spec in study.baselines.items() if b in present}
    parents = {v: p for v, p in study.parents.items() if v in variants}
    return ReportScope(variants=variants, baseline_specs=ran, subsets=tuple(subsets),
                       headline=headline, panels=tuple(panels(summary)), not_applicable=study.not_applicable,
                       present=present, reference=study.reference,
                       references=tuple(r for r in study.references if r in present), parents=parents,
                       changes={v: setting_words(study.own_changes(v)) for v in parents})


def setting_words(settings: Mapping[str, object]) -> str:
    """Settings as YAML writes them in one line, comma-separated (``mirror: false, cv_blend: 0.0``)."""
    return ", ".join(yaml.safe_dump({k: v}, default_flow_style=True).strip()[1:-1] for k, v in settings.items())
