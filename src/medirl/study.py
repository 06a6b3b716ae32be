"""The study grid and its vocabulary, defined once (no torch: the workflow imports it to build the DAG).

Everything that says *which* runs a study has and *where* their results live is here;
the Snakemake rules (``workflow/rules/common.smk``: ``STUDY = Study.from_config(config)``),
the statistics, the report and the tests read it from :class:`Study` and
:class:`RunKey` instead of working it out again.

Vocabulary
----------
The methods' names (:data:`REFERENCE`, :data:`ANCHOR`, :data:`BASELINES`, :data:`REFERENCES`) are
:mod:`medirl.methods`'s, re-exported here.

Grid
----
A study is dataset splits × subsets × seeds (a **cell**, :class:`Cell`: every method of a
cell is scored on the same windows) × methods (the baselines and the variants
``ablations`` of the config, minus the variants not applicable to a dataset). Config
``subset_variants`` narrows the variants of a subset (``benchmark: [original, extended]``:
a subset that scores every test window only for the models of the benchmark table);
the baselines run in every cell; config ``subset_seeds`` gives a subset its own seeds
(``benchmark: [0]``: the full-test-set cells on one seed). Config ``keep_models`` (:class:`KeepModels`) says which
model runs keep their checkpoint ``model.pt``; the others keep only what the tables
read (per-window errors, losses, ``model.json``).

Result-path layout (:mod:`medirl.layout`)
------------------------------------------
One run (:class:`RunKey`) is ``{dataset}/{split}/{subset}/{method}/seed{seed}``, under
``results/train/`` (a folder: ``model.json``, ``losses.csv``, and ``model.pt`` where
``keep_models`` asks), ``results/eval/`` (``.csv``: per-window errors), ``logs/{rule}/``
(``.log``) and ``benchmarks/{rule}/`` (``.tsv``). A job that serves a whole cell (rules
``draw`` and ``baseline``) uses the cell path ``{dataset}/{split}/{subset}/seed{seed}``;
a model job (:class:`ModelJob`: one variant, every seed of its subset) the path
``{dataset}/{split}/{subset}/{variant}`` for its log, benchmark and output folders;
the cell's windows are ``resources/draws/<cell path>.npz`` (:meth:`Cell.draw_npz`).
:class:`RunKey` both formats these paths (also as Snakemake wildcard patterns) and
parses them back.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from medirl.baselines import BaselineSpec
from medirl.configuration import check, parse_config
from medirl.data.config import DatasetConfig, load_datasets
from medirl.data.subsets import SubsetConfig
from medirl.layout import CELL_PATH, MODEL_JOB_PATH, RUN_FIELDS, RUN_PATH, Cell, ModelJob, RunKey
from medirl.methods import (ANCHOR, BASELINE_LABELS, BASELINES, REFERENCE, REFERENCES, baseline_label,
                            variant_order)
from medirl.study_checks import NAME_PATTERN, check_cross_references
from medirl.variant import EXTENDS_KEY, Variant, extended_entries, not_applicable_reason, resolve_variant

__all__ = ["REFERENCE", "ANCHOR", "REMOVABLE_SECTIONS", "LABEL_KEY", "EXTENDS_KEY", "drop_removed_entries", "BASELINES",
           "BASELINE_LABELS", "REFERENCES", "RUN_PATH", "CELL_PATH", "MODEL_JOB_PATH", "RUN_FIELDS", "Cell", "RunKey",
           "ModelJob", "KeepModels", "StatsConfig", "Study", "variant_order", "baseline_label", "NAME_PATTERN"]

@dataclass(frozen=True)
class StatsConfig:
    """Settings of the statistics (config key ``stats``; :mod:`medirl.aggregate` computes with them).

    Defined here, below :mod:`medirl.aggregate`, so that :class:`Study` holds it parsed: the
    aggregate job and the report read the same settings (the report labels the CIs with
    :attr:`ci_level`)."""

    n_boot: int = 2000
    """Hierarchical bootstrap replicates per block (percentile CIs)."""
    n_perm: int = 2000
    """Sign-flip permutations per block for the permutation p-value check."""
    ci_level: float = 0.95
    """Coverage of every confidence interval."""
    rng_seed: int = 20240613
    """Seed of the bootstrap/permutation generator; each block derives its own stream from it."""
    references: tuple[str, ...] = REFERENCES
    """Methods every other method is compared with (paired); missing ones are skipped."""

    def __post_init__(self) -> None:
        check(self.n_boot >= 100, "n_boot", f"must be >= 100 for a percentile CI, got {self.n_boot}")
        check(self.n_perm >= 0, "n_perm", f"must be >= 0, got {self.n_perm}")
        check(0.5 < self.ci_level < 1.0, "ci_level", f"must lie in (0.5, 1), got {self.ci_level}")

    @classmethod
    def from_dict(cls, d: Mapping | None, where: str = "stats") -> "StatsConfig":
        """Build from a config mapping; unknown keys or bad values raise ValueError naming ``where.key``."""
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class KeepModels:
    """Which model runs keep their checkpoint (config ``keep_models``).

    A run keeps ``model.pt`` when its variant, its seed and its subset are each listed;
    a list left out (None) matches any. The config value ``null`` keeps none
    (:meth:`from_config`). A product of lists, so the Snakemake rule that writes the
    checkpoint can be told apart by wildcard constraints alone.
    """

    variants: tuple[str, ...] | None = None
    """Variant names whose runs are kept (None: every variant)."""
    seeds: tuple[int, ...] | None = None
    """Seeds kept (None: every seed)."""
    subsets: tuple[str, ...] | None = None
    """Subsets kept (None: every subset)."""
    enabled: bool = True
    """False: no run keeps its checkpoint."""

    @classmethod
    def from_config(cls, value: Mapping[str, Any] | None, variants: Iterable[str], seeds: Iterable[int],
                    subsets: Iterable[str]) -> "KeepModels":
        """Parse ``keep_models`` (``null``: none); a name the study does not have is an error naming it."""
        if value is None:
            return cls(enabled=False)
        known = {"variants": list(variants), "seeds": list(seeds), "subsets": list(subsets)}
        for key, names in value.items():
            if key not in known:
                raise ValueError(f"keep_models.{key}: unknown key; expected {sorted(known)}")
            unknown = [n for n in names if n not in known[key]]
            if unknown:
                raise ValueError(f"keep_models.{key}: {unknown} not in the study's {key} {known[key]}")
        return cls(**{k: tuple(v) for k, v in value.items()})

    def keeps(self, run: "RunKey") -> bool:
        """True when ``run`` keeps its ``model.pt``."""
        return self.enabled and all(
            allowed is None or value in allowed
            for allowed, value in ((self.variants, run.method), (self.seeds, run.seed), (self.subsets, run.subset)))


UNKNOWN_COUNT = 10_000
"""Windows :meth:`Study.job_cost` assumes for a subset count of ``null`` (every window)."""

#: The key of an ablations entry that names the variant in the report (not a setting).
LABEL_KEY = "label"

REMOVABLE_SECTIONS = ("subsets", "ablations", "subset_variants", "subset_seeds", "baselines")
"""Config sections whose entries an overlay removes by setting them to null."""


def drop_removed_entries(config: dict) -> dict:
    """Remove the null entries of :data:`REMOVABLE_SECTIONS` from a merged config (in place; returned).

    The overlay convention (config/quick.yaml): lists replace, mappings merge, and an
    inherited subset, ablation or per-subset entry set to null is removed. The Snakefile
    applies it before validating the config; the tests build their configs with it.
    """
    for section in REMOVABLE_SECTIONS:
        config[section] = {name: entry for name, entry in (config.get(section) or {}).items() if entry is not None}
    return config


@dataclass(frozen=True)
class Study:
    """One study: its datasets, splits, subsets, seeds and resolved variants (config order).

    Build it with :meth:`from_config` from the merged workflow config (``datasets``,
    ``splits``, ``subsets``, ``seeds``, ``base``, ``ablations``); every name is checked
    there, so a bad entry is an error naming its config key before any job starts.
    """

    datasets: Mapping[str, DatasetConfig]
    """Dataset name -> its entry (every dataset defined, whether the study uses it or not)."""
    splits: tuple[tuple[str, str], ...]
    """(dataset, split) pairs the study runs, in config order."""
    subsets: Mapping[str, Any]
    """Subset name -> its entry as the config writes it (config key ``subsets``: sizes ``{train, val, test}``,
    a built-in name, or null), in config order; the draw jobs' params (:attr:`subset_configs` parsed)."""
    seeds: tuple[int, ...]
    """Run seeds."""
    variants: Mapping[str, Variant]
    """Variant name -> resolved variant (``base`` + its ``ablations`` entry), in config order."""
    base: Mapping[str, Any]
    """The flat settings every variant starts from (config ``base``)."""
    overrides: Mapping[str, Mapping[str, Any]]
    """Variant name -> the settings it changes in :attr:`base` (config ``ablations.<name>``), in config order."""
    subset_variants: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Subset name -> the variants run on it (config ``subset_variants``; every variant where not given)."""
    subset_seeds: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    """Subset name -> the seeds its cells run (config ``subset_seeds``; :attr:`seeds` where not given)."""
    subset_configs: Mapping[str, SubsetConfig] = field(default_factory=dict)
    """Subset name -> its parsed entry (window counts per part and the windows it is scored on), in config order."""
    stats: StatsConfig = StatsConfig()
    """Settings of the statistics (config ``stats``)."""
    keep_models: KeepModels = KeepModels(enabled=False)
    """Which model runs keep their checkpoint (config ``keep_models``)."""
    baselines: Mapping[str, BaselineSpec] = field(default_factory=lambda: BASELINES)
    """Baseline method name -> its entry (config ``baselines``; :data:`BASELINES` where not given), in config order."""
    reference: str = REFERENCE
    """The reference variant (:data:`REFERENCE`)."""
    labels: Mapping[str, str] = field(default_factory=dict)
    """Variant name -> the display name its ablation entry gives (``label``), for the report."""
    parents: Mapping[str, str] = field(default_factory=dict)
    """Variant name -> the ablations entry its entry ``extends`` (its :attr:`overrides` are that entry's with its
    own on top), in config order; the report compares each such variant with its parent ("What the
    extension's parts do")."""

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "Study":
        """The study of a merged workflow config; ``ValueError`` naming the config key on a bad entry."""
        datasets = load_datasets(config["datasets"], where="datasets")
        splits = []
        for dataset, names in config["splits"].items():
            if dataset not in datasets:
                raise ValueError(f"splits.{dataset}: no such dataset; defined under datasets: {sorted(datasets)}")
            for split in names:
                if split not in datasets[dataset].splits:
                    raise ValueError(f"splits.{dataset}: split {split!r} is not defined in "
                                     f"datasets.{dataset}.splits ({sorted(datasets[dataset].splits)})")
                splits.append((dataset, split))
        if not splits:
            raise ValueError("splits: the study selects no dataset split")
        ablations = config["ablations"]
        baselines = cls.baseline_specs(config)
        for name in ablations:
            if name in baselines:
                raise ValueError(f"ablations.{name}: the name is taken by a baseline method ({list(baselines)})")
        base = config["base"]
        for key in (LABEL_KEY, EXTENDS_KEY):
            if key in base:
                raise ValueError(f"base.{key}: belongs to an ablations entry, not to base")
        labels = {name: o[LABEL_KEY] for name, o in ablations.items() if isinstance(o, Mapping) and LABEL_KEY in o}
        for name, text in labels.items():
            if not isinstance(text, str) or not text.strip():
                raise ValueError(f"ablations.{name}.label: expected a non-empty display name, got {text!r}")
        ablations, parents = extended_entries(ablations, strip=(LABEL_KEY,))
        subsets = dict(config["subsets"])
        subset_seeds = _subset_seeds(config.get("subset_seeds") or {}, subsets, tuple(config["seeds"]))
        study = cls(
            datasets=datasets,
            splits=tuple(splits),
            subsets=subsets,
            seeds=tuple(config["seeds"]),
            variants={name: resolve_variant(base, o, where=f"ablations.{name}") for name, o in ablations.items()},
            base=base,
            overrides={name: o or {} for name, o in ablations.items()},
            subset_variants=_subset_variants(config.get("subset_variants") or {}, subsets, ablations),
            subset_seeds=subset_seeds,
            subset_configs={name: SubsetConfig.from_dict(entry, where=f"subsets.{name}")
                            for name, entry in subsets.items()},
            stats=StatsConfig.from_dict(config.get("stats"), where="stats"),
            keep_models=KeepModels.from_config(config.get("keep_models"), ablations, _union(subset_seeds), subsets),
            baselines=baselines,
            labels=labels,
            parents=parents,
        )
        check_cross_references(config, study)
        return study

    @property
    def settings(self) -> dict[str, dict[str, Any]]:
        """Variant name -> its flat settings (:attr:`base` with its :attr:`overrides`), as the model job gets them."""
        return {name: {**self.base, **o} for name, o in self.overrides.items()}

    @staticmethod
    def baseline_specs(config: Mapping[str, Any]) -> Mapping[str, BaselineSpec]:
        """The parsed config ``baselines`` of a workflow config (for one job; no grid)."""
        return _baselines(config.get("baselines"))

    @staticmethod
    def dataset_config(config: Mapping[str, Any], name: str) -> DatasetConfig:
        """The parsed entry ``datasets.<name>`` of a workflow config (for one job; no grid)."""
        return DatasetConfig.from_dict(config["datasets"][name], where=f"datasets.{name}", name=name)

    @property
    def sampler(self) -> dict[str, Any]:
        """The best-of-K sampler of the reference variant (``n_samples``, ``draws``, ``reduction``,
        ``kde_samples``), which the stochastic baselines share: set it in ``base`` so every variant shares it too."""
        variant = self.variants.get(self.reference) or next(iter(self.variants.values()))
        return variant.predict.sampler

    def baseline_params(self, name: str) -> dict[str, Any]:
        """What a ``baseline`` job of ``name`` depends on: its entry and, for a stochastic kind, the
        shared sampler (so a new entry, or a changed one, reruns only its own jobs)."""
        entry = self.baselines[name]
        return {"entry": entry.to_dict(), "sampler": self.sampler if entry.sampled else {}}

    # ------------------------------------------------------------------ grid

    @property
    def dataset_names(self) -> list[str]:
        """Datasets the study runs (those with a selected split), in config order."""
        return list(dict.fromkeys(d for d, _ in self.splits))

    def skip_reason(self, dataset: str, variant: str) -> str | None:
        """Why ``variant`` does not run on ``dataset`` (None: it runs).

        The height z is used where the data has it (``Variant.for_data``), so on data
        without z an ablation that only removes z is the reference model itself (the entry
        it extends, else :attr:`reference`): it is left out of the grid and reported as not
        applicable; so is one that only removes the scene channels on a dataset without scene maps.
        """
        entry = self.datasets[dataset]
        return not_applicable_reason(variant, self.variants, self.parents.get(variant, self.reference), entry.has_z,
                                     dataset, has_scene=entry.scene_context is not None)

    def applies(self, dataset: str, variant: str) -> bool:
        """True when ``variant`` runs on ``dataset``."""
        return self.skip_reason(dataset, variant) is None

    @property
    def not_applicable(self) -> dict[tuple[str, str], str]:
        """(dataset, variant) -> why that variant is left out there, for every such pair of the study."""
        return {(d, v): self.skip_reason(d, v) for d in self.dataset_names for v in self.variants
                if not self.applies(d, v)}

    def cells(self) -> list[Cell]:
        """Every (dataset, split, subset, seed) of the grid: splits, then subsets, then the subset's seeds."""
        return [Cell(d, s, subset, seed) for d, s in self.splits for subset in self.subsets
                for seed in self.seeds_of(subset)]

    @property
    def scored_on(self) -> dict[str, str]:
        """Subset name -> the windows its methods are scored on, ``test`` or ``val`` (config
        ``subsets.<name>.score_on``; the ``scored_on`` column of the tables)."""
        return {name: subset.score_on for name, subset in self.subset_configs.items()}

    def scores_on(self, subset: str) -> str:
        """``test`` or ``val``: the windows every method of ``subset`` is scored on (:attr:`scored_on`)."""
        return self.subset_configs[subset].score_on

    def seeds_of(self, subset: str) -> tuple[int, ...]:
        """The seeds the cells of ``subset`` run (config ``subset_seeds``, else ``seeds``)."""
        return self.subset_seeds.get(subset, self.seeds)

    @property
    def every_seed(self) -> list[int]:
        """Every seed some subset runs, ascending."""
        return _union({subset: self.seeds_of(subset) for subset in self.subsets})

    def model_runs(self) -> list[RunKey]:
        """Every (dataset, split, subset, variant, seed) that is trained and evaluated."""
        return [cell.run(v) for cell in self.cells() for v in self.subset_variants.get(cell.subset, self.variants)
                if self.applies(cell.dataset, v)]

    def model_jobs(self) -> list[ModelJob]:
        """Every model job (rule ``model``): each (dataset, split, subset, variant) with runs, in grid order."""
        return list(dict.fromkeys(run.job() for run in self.model_runs()))

    def job_runs(self, job: ModelJob) -> list[RunKey]:
        """The runs ``job`` trains and scores: one per seed of its subset."""
        return [job.run(seed) for seed in self.seeds_of(job.subset)]

    def job_cost(self, job: ModelJob) -> float:
        """A model job's relative cost, its scheduling priority (rule ``model``: the costliest start first).

        ``seeds x states x moves x (training windows x epochs + scored windows)``, in units of
        a million: soft value iteration over the lattice dominates both training and
        forecasting (no training term for a job that forecasts with another's networks, :meth:`trained_by`). A count of ``null`` (every window) is unknown before the windows are
        cut and counts as :data:`UNKNOWN_COUNT`. Started last, the one univ job of the
        benchmark subset would run alone at the end of the study.
        """
        variant = self.variants[job.variant]
        sizes = self.subset_configs[job.subset]

        def count(part: str) -> int:
            value = getattr(sizes, part)
            return UNKNOWN_COUNT if value is None else value

        lattice = variant.lattice
        scored = count(sizes.score_on)
        trained = 0 if self.trained_by(job) else count("train") * variant.train.epochs
        per_seed = lattice.n_states * lattice.n_actions * (trained + scored)
        return len(self.seeds_of(job.subset)) * per_seed / 1e6

    def job_priority(self, job: ModelJob) -> float:
        """Rule ``model``'s scheduling priority: :meth:`job_cost`, plus the largest cost of the jobs that wait for
        ``job``'s networks (:meth:`trained_by`, :meth:`deterministic_sources`), so a cheap job that a costly one
        reads starts before the costly one would have."""
        return self.job_cost(job) + max((self.job_cost(d) for d in self._waiting_for.get(job, ())), default=0.0)

    @functools.cached_property
    def _waiting_for(self) -> Mapping[ModelJob, tuple[ModelJob, ...]]:
        """Model job -> the jobs that read its trained networks, worked out once per study."""
        waiting: dict[ModelJob, list[ModelJob]] = {}
        for job in self.model_jobs():
            for source in filter(None, [self.trained_by(job), *self.deterministic_sources(job)]):
                waiting.setdefault(source, []).append(job)
        return MappingProxyType({k: tuple(v) for k, v in waiting.items()})

    def trained_by(self, job: ModelJob) -> ModelJob | None:
        """The model job whose trained networks ``job``'s runs forecast with, or None where ``job`` trains its own
        (:attr:`forecast_sources`)."""
        return self.forecast_sources.get(job)

    @functools.cached_property
    def forecast_sources(self) -> Mapping[ModelJob, ModelJob]:
        """Model job -> the job whose trained networks it forecasts with, for every job that trains nothing;
        worked out once per study (the rule's input and params ask for every job).

        An entry that ``extends`` another and changes only forecast settings (``cv_blend``,
        ``reduction``: :meth:`medirl.variant.Variant.same_network`) would train the very network of
        that entry again, seed for seed. Where that entry runs in the same cell, its job keeps the
        weights and ``job`` forecasts with them instead (rule ``model``). Along a chain of such entries
        the one farthest up that runs in the cell trains."""
        sources = {}
        for job in self.model_jobs():
            name = job.variant
            while (parent := self.parents.get(name)) is not None and self.variants[parent].same_network(self.variants[name]):
                name = parent
                if parent in self.subset_variants.get(job.subset, self.variants) and self.applies(job.dataset, parent):
                    sources[job] = ModelJob(job.dataset, job.split, job.subset, parent)
        return MappingProxyType(sources)

    def deterministic_sources(self, job: ModelJob) -> list[ModelJob]:
        """The model jobs whose trained networks may give ``job``'s deterministic forecasts: those of the entries its
        ``deterministic_from`` names, in the same (dataset, split, subset) (:mod:`medirl.choice`)."""
        return [dataclasses.replace(job, variant=name) for name in self.variants[job.variant].predict.deterministic_from]

    def serves_others(self, job: ModelJob) -> bool:
        """True when another model job forecasts with ``job``'s trained networks (:meth:`trained_by`) or may take
        its deterministic forecast from them (:meth:`deterministic_sources`)."""
        return job in self._waiting_for

    def kept_seeds(self, job: ModelJob) -> list[int]:
        """The seeds of ``job`` whose runs write their checkpoint: those :class:`KeepModels` keeps, and
        every seed of a job whose networks another job forecasts with or chooses from (:meth:`serves_others`)."""
        serves = self.serves_others(job)
        return [run.seed for run in self.job_runs(job) if serves or self.keep_models.keeps(run)]

    def kept_runs(self) -> list[RunKey]:
        """The model runs config ``keep_models`` keeps (:class:`KeepModels`)."""
        return [run for run in self.model_runs() if self.keep_models.keeps(run)]

    def checkpoint_runs(self) -> list[RunKey]:
        """Every model run that writes its checkpoint ``model.pt``: the kept runs (:meth:`kept_runs`) and
        the runs of the jobs that other jobs forecast with (:meth:`kept_seeds`)."""
        return [job.run(seed) for job in self.model_jobs() for seed in self.kept_seeds(job)]

    def baseline_runs(self) -> list[RunKey]:
        """Every baseline run: each baseline in each cell."""
        return [cell.run(b) for cell in self.cells() for b in self.baselines]

    def runs(self) -> list[RunKey]:
        """Every run with a per-window error file: the baselines', then the models'."""
        return self.baseline_runs() + self.model_runs()

    @property
    def run_variants(self) -> list[str]:
        """Variants with at least one model run (config order)."""
        ran = {r.method for r in self.model_runs()}
        return [v for v in self.variants if v in ran]

    # ------------------------------------------------------------ vocabulary

    @property
    def variant_order(self) -> list[str]:
        """Variants in config order, the reference first."""
        return variant_order(self.variants, self.reference)

    @property
    def method_order(self) -> list[str]:
        """Every method in display order: the variants (reference first), then the baselines."""
        return self.variant_order + list(self.baselines)

    @property
    def compared_with(self) -> tuple[str, ...]:
        """The methods ``summary.csv`` pairs every other method with: ``stats.references``, then each entry
        that another entry with runs ``extends`` (:attr:`parents`), whose comparisons the report's "What the
        extension's parts do" reads (rule ``aggregate``'s statistics settings)."""
        ran = set(self.run_variants)
        return tuple(dict.fromkeys([*self.stats.references, *(p for v, p in self.parents.items() if v in ran)]))

    @property
    def summary_stats(self) -> StatsConfig:
        """The statistics settings ``summary.csv`` is computed with (rule ``aggregate``): config ``stats`` with
        the references :attr:`compared_with`."""
        return dataclasses.replace(self.stats, references=self.compared_with)

    def own_changes(self, name: str) -> Mapping[str, Any]:
        """The settings variant ``name`` changes in the entry it ``extends`` (:attr:`parents`), or in :attr:`base`."""
        parent = self.parents.get(name)
        if parent is None:
            return self.overrides[name]
        start = self.settings[parent]
        return {k: v for k, v in self.settings[name].items() if k not in start or start[k] != v}

    @property
    def references(self) -> list[str]:
        """Of :attr:`reference` and :data:`ANCHOR` (:data:`REFERENCES` by default), those with runs in this study."""
        present = set(self.run_variants) | set(self.baselines)
        return [r for r in (self.reference, ANCHOR) if r in present]


def _baselines(value: Mapping[str, Any] | None) -> Mapping[str, BaselineSpec]:
    """Config ``baselines`` parsed (:data:`BASELINES` when not given); the anchor must be constant velocity."""
    if not value:
        return BASELINES
    parsed = {name: BaselineSpec.from_dict(entry or {}, where=f"baselines.{name}") for name, entry in value.items()}
    if parsed.get(ANCHOR, BaselineSpec("linear")).kind != "cv":
        raise ValueError(f"baselines.{ANCHOR}: every method is compared with it; it must be an entry of kind cv")
    return MappingProxyType(parsed)


def _union(subset_seeds: Mapping[str, tuple[int, ...]]) -> list[int]:
    """The seeds of every subset, ascending (``subset_seeds`` completed for every subset)."""
    return sorted({seed for seeds in subset_seeds.values() for seed in seeds})


def _subset_seeds(value: Mapping[str, Iterable[int]], subsets: Mapping[str, Any],
                  seeds: tuple[int, ...]) -> dict[str, tuple[int, ...]]:
    """Config ``subset_seeds`` completed: every subset -> its seeds (``seeds`` where not given)."""
    for subset, listed in value.items():
        if subset not in subsets:
            raise ValueError(f"subset_seeds.{subset}: no such subset; subsets: {list(subsets)}")
        if not listed:
            raise ValueError(f"subset_seeds.{subset}: empty; remove the subset instead")
    return {subset: tuple(value.get(subset, seeds)) for subset in subsets}


def _subset_variants(value: Mapping[str, Iterable[str]], subsets: Mapping[str, Any],
                     ablations: Mapping[str, Any]) -> dict[str, tuple[str, ...]]:
    """Config ``subset_variants`` completed: every subset -> its variants in config order (all where not given)."""
    for subset, names in value.items():
        if subset not in subsets:
            raise ValueError(f"subset_variants.{subset}: no such subset; subsets: {list(subsets)}")
        unknown = [n for n in names if n not in ablations]
        if unknown:
            raise ValueError(f"subset_variants.{subset}: {unknown} are not variants (ablations: {list(ablations)})")
        if not names:
            raise ValueError(f"subset_variants.{subset}: empty; remove the subset instead")
    return {subset: tuple(v for v in ablations if subset not in value or v in value[subset]) for subset in subsets}
