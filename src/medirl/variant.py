"""Model variants: the flat ``base`` + ``ablations`` settings routed to concept configs.

The study config gives one flat mapping of base settings and, per ablation, a flat
mapping of overrides (``docs/DESIGN.md``, "Variant settings"). :func:`resolve_variant`
merges them and routes every key to the concept config that owns a field of that
name:

=====================  ==========================================================
concept config         keys
=====================  ==========================================================
``LatticeConfig``      cells_forward, cells_back, cells_side, min_cell_size
``FeatureConfig``      state_dims, channels, sam_sectors, sam_ring_edges
``ModelConfig``        architecture, hidden_sizes, activation, dense_pool
``TrainConfig``        loss, gamma, learning_rate, weight_decay, batch_size, epochs, patience
``PredictConfig``      n_samples
=====================  ==========================================================

A key no concept owns is an error naming ``where`` and the key, so a typo in an
ablation can never silently run the base model.

Every concept config is parsed by :func:`medirl.configuration.parse_config`. This
module imports the concept modules only inside functions, which keeps the import
graph acyclic (``train`` needs :class:`Variant`, :class:`Variant` needs ``TrainConfig``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

from medirl.configuration import parse_config

__all__ = ["Variant", "resolve_variant", "not_applicable_reason"]

def _concepts() -> dict[str, type]:
    """Concept name -> config class, in routing order (imported here to avoid an import cycle)."""
    from medirl.features import FeatureConfig, LatticeConfig
    from medirl.model import ModelConfig
    from medirl.predict import PredictConfig
    from medirl.train import TrainConfig

    return {
        "lattice": LatticeConfig,
        "features": FeatureConfig,
        "model": ModelConfig,
        "train": TrainConfig,
        "predict": PredictConfig,
    }


@dataclass(frozen=True)
class Variant:
    """One fully resolved model variant: every setting a training/forecast job needs."""

    lattice: Any
    """``medirl.features.LatticeConfig``: lattice extent and cell size."""
    features: Any
    """``medirl.features.FeatureConfig``: feature channels."""
    model: Any
    """``medirl.model.ModelConfig``: reward network."""
    train: Any
    """``medirl.train.TrainConfig``: objective and optimiser."""
    predict: Any
    """``medirl.predict.PredictConfig``: forecasting."""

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

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """JSON-able nested mapping ``{concept: {field: value}}`` (tuples become lists)."""

        def plain(v: Any) -> Any:
            return list(v) if isinstance(v, tuple) else v

        return {
            concept: {f.name: plain(getattr(getattr(self, concept), f.name)) for f in dataclasses.fields(getattr(self, concept))}
            for concept in _concepts()
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "variant") -> "Variant":
        """Inverse of :meth:`to_dict`; every concept section is validated."""
        if not isinstance(d, Mapping):
            raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
        concepts = _concepts()
        unknown = sorted(set(d) - set(concepts))
        if unknown:
            raise ValueError(f"{where}: unknown section(s) {unknown}; allowed: {sorted(concepts)}")
        return cls(**{name: parse_config(c, d.get(name), f"{where}.{name}") for name, c in concepts.items()})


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
    concepts = _concepts()
    owner = {f.name: concept for concept, c in concepts.items() for f in dataclasses.fields(c)}
    routed: dict[str, dict[str, Any]] = {concept: {} for concept in concepts}
    for key, value in flat.items():
        if key not in owner:
            raise ValueError(f"{where}.{key}: unknown variant setting; known: {sorted(owner)}")
        routed[owner[key]][key] = value
    # Errors name the flat key under ``where`` (the user wrote flat keys, not sections).
    return Variant(**{concept: parse_config(c, routed[concept], where) for concept, c in concepts.items()})


def not_applicable_reason(name: str, variants: Mapping[str, Variant], reference: str, has_z: bool,
                          dataset: str) -> str | None:
    """Why variant ``name`` does not run on ``dataset``, or None when it does.

    An ablation is void on a dataset when, as it runs there (:meth:`Variant.for_data`),
    it is the very same model as the reference variant although its settings differ:
    removing z on data that has no z. Running it would only repeat the reference.
    """
    if name == reference or reference not in variants:
        return None
    variant, base = variants[name], variants[reference]
    if variant != base and variant.for_data(has_z) == base.for_data(has_z):
        return (f"on {dataset} (no height z recorded) {name} is the same model as {reference}: "
                f"the settings it changes do not exist in these data")
    return None
