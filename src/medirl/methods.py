"""The study's methods vocabulary: the reference variant, the anchor baseline, the default
baselines and their display names (no torch; :mod:`medirl.study` re-exports every name).

:data:`REFERENCE`
    the variant every ablation is compared with (``original``: the paper's model),
    and against which an ablation can be void (:func:`medirl.variant.not_applicable_reason`).
:data:`BASELINES`
    the default baseline entries (config ``baselines``: method name -> ``{kind, parameters}``,
    :class:`medirl.baselines.BaselineSpec`; the kinds are :data:`medirl.baselines.BASELINE_KINDS`);
    each is scored on the very test windows the models of its cell are scored on.
    **Adding a baseline is one config entry**: the rule ``baseline`` is one job per
    (cell, baseline) with only that entry in its params, so a new entry plans only its jobs.
:data:`ANCHOR`
    the baseline every method is also compared with (constant velocity).
:data:`REFERENCES`
    the methods the statistics pair every other method with (``StatsConfig.references``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import MappingProxyType

from medirl.baselines import BaselineSpec

__all__ = ["REFERENCE", "ANCHOR", "BASELINES", "baseline_label", "BASELINE_LABELS", "REFERENCES", "variant_order"]

REFERENCE = "original"
"""The variant every ablation is compared with (the paper's network and objective)."""

ANCHOR = "cv"
"""The baseline every method is also compared with: constant velocity."""



BASELINES: Mapping[str, BaselineSpec] = MappingProxyType({
    ANCHOR: BaselineSpec("cv"),
    "linear": BaselineSpec("linear"),
    "cv_sampled": BaselineSpec("cv_sampled"),
    "cvm_s": BaselineSpec("cvm_s"),
})
"""The default baseline entries (config ``baselines``, which config/config.yaml spells out), in report order."""


def baseline_label(name: str, entry: BaselineSpec) -> str:
    """Display name of baseline ``name``: its kind's label, with the name where it differs from the kind."""
    label = entry.kind_spec.label
    return label if name == entry.kind else f"{label} ({name})"


BASELINE_LABELS: Mapping[str, str] = MappingProxyType({name: baseline_label(name, b) for name, b in BASELINES.items()})
"""Display name of each default baseline (the report's wording)."""

REFERENCES: tuple[str, ...] = (REFERENCE, ANCHOR)
"""Methods every other method is compared with, paired (default of ``StatsConfig.references``)."""


def variant_order(names: Iterable[str], reference: str = REFERENCE) -> list[str]:
    """Variant names in config order with ``reference`` first (when present)."""
    names = list(names)
    return ([reference] if reference in names else []) + [n for n in names if n != reference]
