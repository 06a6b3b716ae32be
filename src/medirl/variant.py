"""Model variants: the flat ``base`` + ``ablations`` settings routed to concept configs.

The study config gives one flat mapping of base settings and, per ablation, a flat
mapping of overrides (``docs/DESIGN.md``, "Variant settings"). :func:`resolve_variant`
merges them and routes every key to the concept config that owns a field of that
name:

=====================  ====================================================================================
concept config         keys
=====================  ====================================================================================
``LatticeConfig``      cells_forward, cells_back, cells_side, min_cell_size, cell_scale, forward_moves, side_moves
``FeatureConfig``      state_dims, channels, sam_sectors, sam_ring_edges
``ModelConfig``        architecture, hidden_sizes, activation, dense_pool, action_reward
``TrainConfig``        loss, gamma, learning_rate, weight_decay, batch_size, epochs, patience, early_stopping, mirror
``PredictConfig``      n_samples, timing, oversample, reduction, kde_samples, cv_blend, deterministic_from
=====================  ====================================================================================

(the configs, and each key's meaning, are in :mod:`medirl.settings`; the table is
checked against them by ``tests/test_variant.py``). A key no concept owns is an error
naming ``where`` and the key, so a typo in an ablation can never silently run the
base model. Every concept config is parsed by :func:`medirl.configuration.parse_config`.
An ablations entry may start from another entry (``extends``, :func:`extended_entries`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

from medirl.configuration import parse_config
from medirl.settings import FeatureConfig, LatticeConfig, ModelConfig, PredictConfig, TrainConfig

__all__ = ["Variant", "CONCEPTS", "EXTENDS_KEY", "resolve_variant", "extended_entries", "not_applicable_reason"]

#: The key of an ablations entry that names another entry whose settings it starts from (not a setting):
#: ``extended_no_mirror: {extends: extended, mirror: false}`` is ``extended`` with ``mirror`` changed.
EXTENDS_KEY = "extends"

CONCEPTS: Mapping[str, type] = MappingProxyType({
    "lattice": LatticeConfig,
    "features": FeatureConfig,
    "model": ModelConfig,
    "train": TrainConfig,
    "predict": PredictConfig,
})
"""Concept (a :class:`Variant` field) -> its config class, in routing order."""


@dataclass(frozen=True)
class Variant:
    """One fully resolved model variant: every setting a training/forecast job needs."""

    lattice: LatticeConfig
    """Lattice extent and cell size (:mod:`medirl.lattice`)."""
    features: FeatureConfig
    """Feature channels (:mod:`medirl.features`)."""
    model: ModelConfig
    """Reward network (:mod:`medirl.model`)."""
    train: TrainConfig
    """Objective and optimiser (:mod:`medirl.train`)."""
    predict: PredictConfig
    """Forecasting (:mod:`medirl.predict`)."""

    @property
    def requires_z(self) -> bool:
        """True when the state includes the height z (``"z" in state_dims``) and
        the ``coords`` channel that carries it is selected: such a variant is
        "not applicable" on data without z."""
        return "z" in self.features.state_dims and "coords" in self.features.channels

    def for_data(self, has_z: bool) -> "Variant":
        """The variant as it runs on a dataset: the height z is used where the data has it.

        On data without z, ``z`` is dropped from ``state_dims`` (the paper's 3-D state
        becomes the 2-D state there), so the base variant still runs on ETH/UCY and
        only an ablation that *removes* z becomes void (see :func:`not_applicable_reason`).
        """
        if has_z or "z" not in self.features.state_dims:
            return self
        state_dims = tuple(d for d in self.features.state_dims if d != "z")
        return dataclasses.replace(self, features=dataclasses.replace(self.features, state_dims=state_dims))

    def same_network(self, other: "Variant") -> bool:
        """True when ``other`` differs from this variant at most in its forecast settings (``predict``):
        trained with the same seed on the same windows, the two give the very same network, so one
        training serves both (:meth:`medirl.study.Study.trained_by`)."""
        return dataclasses.replace(self, predict=other.predict) == other

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """JSON-able nested mapping ``{concept: {field: value}}`` (tuples become lists)."""

        def plain(v: Any) -> Any:
            return list(v) if isinstance(v, tuple) else v

        return {
            concept: {f.name: plain(getattr(getattr(self, concept), f.name)) for f in dataclasses.fields(getattr(self, concept))}
            for concept in CONCEPTS
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "variant") -> "Variant":
        """Inverse of :meth:`to_dict`; every concept section is validated."""
        if not isinstance(d, Mapping):
            raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
        unknown = sorted(set(d) - set(CONCEPTS))
        if unknown:
            raise ValueError(f"{where}: unknown section(s) {unknown}; allowed: {sorted(CONCEPTS)}")
        return cls(**{name: parse_config(c, d.get(name), f"{where}.{name}") for name, c in CONCEPTS.items()})


def resolve_variant(base: Mapping[str, Any], overrides: Mapping[str, Any] | None, where: str) -> Variant:
    """Merge flat ``overrides`` over flat ``base`` and route each key to its concept config.

    Args:
        base: flat base settings (``config.yaml: base``).
        overrides: flat overrides of one ablation (may be empty/None for the base variant).
        where: key path used in error messages, e.g. ``"ablations.no_hidden_layer"``.

    Raises:
        ValueError: naming ``where`` and the key for unknown keys or bad values.
    """
    for name, mapping in (("base", base), (where, overrides)):
        if mapping is not None and not isinstance(mapping, Mapping):
            raise ValueError(f"{name}: expected a mapping, got {type(mapping).__name__}")
    if base:
        # Validated on its own first, so that a bad base value is reported as
        # ``base.<key>`` and not as a key of whichever ablation happened to be resolved.
        _route(base, "base")
    return _route({**(base or {}), **(overrides or {})}, where)


def _route(flat: Mapping[str, Any], where: str) -> Variant:
    """Route every flat key to the concept config owning a field of that name; parse each."""
    owner = {f.name: concept for concept, c in CONCEPTS.items() for f in dataclasses.fields(c)}
    routed: dict[str, dict[str, Any]] = {concept: {} for concept in CONCEPTS}
    for key, value in flat.items():
        if key not in owner:
            raise ValueError(f"{where}.{key}: unknown variant setting; known: {sorted(owner)}")
        routed[owner[key]][key] = value
    # Errors name the flat key under ``where`` (the user wrote flat keys, not sections).
    return Variant(**{concept: parse_config(c, routed[concept], where) for concept, c in CONCEPTS.items()})


def extended_entries(ablations: Mapping[str, Any], strip: tuple[str, ...] = ()) -> tuple[dict[str, Any], dict[str, str]]:
    """Config ``ablations`` without the entries' keys ``strip`` (a display name) and with each ``extends``
    (:data:`EXTENDS_KEY`) resolved: an entry that ``extends`` another starts from that entry's resolved
    overrides (chains resolve in turn), its own keys on top. Returns (the overrides of base per entry,
    entry -> the entry it extends). An ``extends`` that names no other entry, or a chain that comes back
    to itself, is a ValueError naming the key (an entry that changes nothing of its parent is refused when
    the study is built, :func:`medirl.study_checks.check_cross_references`)."""
    own = {name: {k: v for k, v in o.items() if k not in strip} if isinstance(o, Mapping) else o
           for name, o in ablations.items()}
    parents = {}
    for name, entry in own.items():
        if isinstance(entry, Mapping) and EXTENDS_KEY in entry:
            parent = entry[EXTENDS_KEY]
            if not isinstance(parent, str) or parent not in own or parent == name:
                raise ValueError(f"ablations.{name}.{EXTENDS_KEY}: {parent!r} is not another ablations entry "
                                 f"(entries: {list(own)})")
            parents[name] = parent
    resolved: dict[str, Any] = {}

    def resolve(name: str, seen: tuple[str, ...]) -> Any:
        if name in seen:
            raise ValueError(f"ablations.{seen[0]}.{EXTENDS_KEY}: the chain {' -> '.join((*seen, name))} "
                             "comes back to itself")
        if name not in resolved:
            entry = own[name]
            if name in parents:
                changes = {k: v for k, v in entry.items() if k != EXTENDS_KEY}
                entry = {**(resolve(parents[name], (*seen, name)) or {}), **changes}
            resolved[name] = entry
        return resolved[name]

    for name in own:
        resolve(name, ())
    return resolved, parents


def not_applicable_reason(name: str, variants: Mapping[str, Variant], reference: str, has_z: bool,
                          dataset: str, has_scene: bool = True) -> str | None:
    """Why variant ``name`` does not run on ``dataset``, or None when it does.

    An ablation is void on a dataset when, as it runs there (:meth:`Variant.for_data`),
    it is the very same model as ``reference`` (the reference variant, or the entry it extends)
    although its settings differ: removing z on data that has no z. Running it would only repeat
    the reference. Likewise an ablation that only removes the ``scene`` channels on a dataset
    without scene maps (``has_scene`` false), where those channels are 'unknown' for every window
    and carry nothing (:mod:`medirl.scene`).
    """
    if name == reference or reference not in variants:
        return None
    variant, base = variants[name], variants[reference]
    if variant != base and variant.for_data(has_z) == base.for_data(has_z):
        return (f"on {dataset} (no height z recorded) {name} is the same model as {reference}: "
                f"the settings it changes do not exist in these data")
    if not has_scene and variant != base and _without_scene(variant.for_data(has_z)) == _without_scene(base.for_data(has_z)):
        return (f"on {dataset} (no scene maps) {name} is {reference} without its scene channels, which are "
                f"'unknown' for every window there: the settings it changes carry nothing in these data")
    return None


def _without_scene(variant: Variant) -> Variant:
    """``variant`` without the ``scene`` channel group (the comparison of :func:`not_applicable_reason`)."""
    channels = tuple(c for c in variant.features.channels if c != "scene")
    return dataclasses.replace(variant, features=dataclasses.replace(variant.features, channels=channels))
