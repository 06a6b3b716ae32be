"""The checks run when a study is built (:meth:`medirl.study.Study.from_config`): everything a
later job looks up by name, and what a model job must fit, so that a bad entry is a
``ValueError`` naming its config key before any job runs (no torch)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from medirl.footprint import MODEL_JOB_MEM_MB, model_job_parts
from medirl.methods import REFERENCES
from medirl.settings import BEST_OF_K

if TYPE_CHECKING:  # the study module imports this one; the type is for annotations only
    from medirl.study import Study

__all__ = ["NAME_PATTERN", "check_cross_references"]

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_]{0,63}$"
"""A dataset, split, subset or ablation name: it is a path component and a wildcard value
(at most 64 characters, so every result path stays far below the file-name limit); the
schema's ``$defs.name`` is the same pattern (tested)."""


def check_cross_references(config: Mapping[str, Any], study: Study) -> None:
    """Everything a later job looks up by name, and what a model job must fit, checked when
    the grid is built: a bad entry is a ``ValueError`` naming its config key before any job.

    Names (:data:`NAME_PATTERN`), the report's subsets, dataset, scene-figure split and variant
    (config ``report``), ``stats.references``, the training windows each baseline is fitted on, each model
    job's memory estimate
    (:func:`medirl.footprint.model_job_parts`) against the rule's :data:`~medirl.footprint.MODEL_JOB_MEM_MB`,
    no ``cv_blend: fit`` or ``deterministic_from`` on a subset scored on validation windows, the entries
    ``deterministic_from`` names (:mod:`medirl.choice`), an entry that ``extends`` another and
    changes something of it, and ``n_samples`` = :data:`~medirl.settings.BEST_OF_K` (the columns are named for it).
    """
    _check_names(study)
    _check_report_keys(config.get("report") or {}, study)
    _check_stats_references((config.get("stats") or {}).get("references"), study)
    _check_memory(study)
    _check_baseline_training(study)
    _check_fitted_settings(study)
    _check_deterministic_sources(study)
    for name, parent in study.parents.items():
        if study.variants[name] == study.variants[parent]:
            raise ValueError(f"ablations.{name}: extends {parent} but changes none of its settings "
                             f"(its own keys: {dict(study.own_changes(name)) or 'none'})")
    for name, variant in study.variants.items():
        if variant.predict.n_samples != BEST_OF_K:
            raise ValueError(f"ablations.{name}.n_samples: {variant.predict.n_samples}, but the best-of-K columns "
                             f"(ade_best20, fde_best20) and the report are for K = {BEST_OF_K}; set n_samples: "
                             f"{BEST_OF_K}")


def _check_fitted_settings(study: Study) -> None:
    """No variant fits a forecast setting (``cv_blend: fit``, :mod:`medirl.blend`) on a subset scored on
    its validation windows: the weight would be chosen on the very windows that score it."""
    for subset, sizes in study.subset_configs.items():
        if sizes.score_on != "val":
            continue
        for name in study.subset_variants.get(subset, tuple(study.variants)):
            if study.variants[name].predict.fits_cv_blend:
                raise ValueError(f"ablations.{name}.cv_blend: 'fit' chooses the weight on the run's validation "
                                 f"windows, but subsets.{subset} (score_on: val) scores {name} on those very windows; "
                                 f"give {name} a number for cv_blend in this study")
            if study.variants[name].predict.deterministic_from:
                raise ValueError(f"ablations.{name}.deterministic_from: chooses the network of the deterministic "
                                 f"forecast on the run's validation windows, but subsets.{subset} (score_on: val) "
                                 f"scores {name} on those very windows; set deterministic_from: [] in this study")


def _check_deterministic_sources(study: Study) -> None:
    """Every entry ``deterministic_from`` names (:mod:`medirl.choice`) is another entry that trains its own network,
    chooses none itself, and runs in every cell where the naming entry runs, so its job keeps the network the naming
    entry's job reads (:meth:`medirl.study.Study.deterministic_sources`)."""
    jobs = set(study.model_jobs())
    for job in study.model_jobs():
        for source in study.deterministic_sources(job):
            key = f"ablations.{job.variant}.deterministic_from"
            name = source.variant
            if name not in study.variants or name == job.variant:
                raise ValueError(f"{key}: {name!r} is not another ablations entry (have {sorted(study.variants)})")
            if study.variants[name].predict.deterministic_from:
                raise ValueError(f"{key}: {name} chooses its own deterministic forecast from "
                                 f"{list(study.variants[name].predict.deterministic_from)}; name entries that do not")
            if source not in jobs:
                raise ValueError(f"{key}: {name} does not run in {job.dataset}/{job.split}, subset {job.subset}, where "
                                 f"{job.variant} runs; add it to subset_variants.{job.subset}, or leave it out there")
            if study.trained_by(source) is not None:
                raise ValueError(f"{key}: {name} changes only forecast settings of {study.trained_by(source).variant} "
                                 f"and trains no network of its own; name an entry that trains one")


def _check_baseline_training(study: Study) -> None:
    """Every subset draws at least the training windows each baseline kind of the study is fitted on
    (:attr:`medirl.baselines.BaselineKind.min_train`), so no baseline job fails after the model jobs ran."""
    for name, subset in study.subset_configs.items():
        for baseline, spec in study.baselines.items():
            need = spec.kind_spec.min_train
            if subset.train is not None and subset.train < need:
                raise ValueError(f"subsets.{name}.train: {subset.train} training window(s), but baselines.{baseline} "
                                 f"(kind {spec.kind}) is fitted on at least {need} moving ones; draw at least {need}")


def _check_names(study: Study) -> None:
    """Every name that becomes a path component matches :data:`NAME_PATTERN`."""
    named = [("datasets", study.datasets), ("subsets", study.subsets), ("ablations", study.variants)]
    named += [(f"datasets.{d}.splits", study.datasets[d].splits) for d in study.datasets]
    for section, names in named:
        for name in names:
            if not re.fullmatch(NAME_PATTERN, name):
                shown = name if len(name) <= 40 else name[:40] + "..."
                raise ValueError(f"{section}.{shown}: a name must match {NAME_PATTERN} (letters, digits and "
                                 f"underscores, at most 64 characters; it is a file path component), "
                                 f"got {len(name)} characters")


def _check_report_keys(report: Mapping[str, Any], study: Study) -> None:
    """Config ``report``: the subsets it names exist, the dataset it names has a split in the study,
    the scene figures' split and variant exist too."""
    for key in ("benchmark_subset", "headline_subset"):
        name = report.get(key)
        if name is not None and name not in study.subsets:
            raise ValueError(f"report.{key}: {name!r} is not a subset of the study (subsets: {list(study.subsets)}; "
                             "an overlay that removes a subset must also change this key)")
    dataset = report.get("benchmark_dataset")
    if dataset is not None and dataset not in study.datasets:
        raise ValueError(f"report.benchmark_dataset: {dataset!r} is not a dataset (datasets: {sorted(study.datasets)})")
    if dataset is not None and dataset not in study.dataset_names:
        raise ValueError(f"report.benchmark_dataset: {dataset!r} has no split in the study (config splits runs "
                         f"{study.dataset_names}), so the benchmark table would be empty")
    split = report.get("scene_figure_split")
    run_splits = [s for _, s in study.splits]
    if split is not None and split not in run_splits:
        raise ValueError(f"report.scene_figure_split: {split!r} is not a split the study runs (splits: {run_splits})")
    variant = report.get("scene_figure_variant")
    if variant is not None and variant not in study.variants:
        raise ValueError(f"report.scene_figure_variant: {variant!r} is not a variant (ablations: {list(study.variants)})")


def _check_stats_references(references: Iterable[str] | None, study: Study) -> None:
    """``stats.references``: methods of the study, including :data:`REFERENCE` and :data:`ANCHOR`
    wherever the study has them (the report's tables read the ``vs_original_*`` and ``vs_cv_*``
    columns); None keeps the default :data:`REFERENCES`."""
    if references is None:
        return
    references = list(references)
    methods = list(study.variants) + list(study.baselines)
    unknown = [r for r in references if r not in methods]
    if unknown:
        raise ValueError(f"stats.references: {unknown} are not methods of the study (variants and baselines: {methods})")
    missing = [r for r in REFERENCES if r in methods and r not in references]
    if missing:
        raise ValueError(f"stats.references: must include {missing} (the report compares every method with "
                         f"{list(REFERENCES)}); got {references}")


def _check_memory(study: Study) -> None:
    """Each model job's memory estimate fits the rule's declared ``mem_mb`` (:mod:`medirl.footprint`);
    the error names the variant and what the estimate is made of."""
    for job in study.model_jobs():
        variant, subset = study.variants[job.variant], study.subset_configs[job.subset]
        # A forecast-only entry's job trains nothing: it holds no training batch and no network inputs.
        trains = study.trained_by(job) is None
        parts = model_job_parts(variant, subset.test, subset.train if trains else 0, subset.val if trains else 0)
        need = sum(parts.values())
        if need > MODEL_JOB_MEM_MB:
            lattice, predict, model = variant.lattice, variant.predict, variant.model
            raise ValueError(
                f"ablations.{job.variant}: a model job (subset {job.subset}) needs at least {need:,.0f} MB, over the "
                f"{MODEL_JOB_MEM_MB} MB the rule model declares (medirl.footprint): the log-policy on the lattice "
                f"(cells_forward={lattice.cells_forward}, cells_back={lattice.cells_back}, cells_side="
                f"{lattice.cells_side}, forward_moves={lattice.forward_moves}, side_moves={lattice.side_moves}: "
                f"{lattice.n_states} states x {lattice.n_actions} moves, batch_size {variant.train.batch_size}) "
                f"{parts['policy']:,.0f} MB, the rollouts (max(oversample, kde_samples) = "
                f"{max(predict.draws, predict.kde_samples)} per window) {parts['rollouts']:,.0f} MB, the networks "
                f"({model.architecture}, hidden_sizes {list(model.hidden_sizes)}) "
                f"{parts['networks']:,.0f} MB, the network inputs of the training and validation windows (subset "
                f"{job.subset}: train {subset.train}, val {subset.val}"
                f"{', mirrored' if variant.train.mirror else ''}) {parts['inputs']:,.0f} MB; make the largest of them smaller")
