"""Variant routing, validation and round trip (medirl.variant)."""

import json
import re

import pytest

from medirl.settings import FeatureConfig, LatticeConfig, ModelConfig, TrainConfig
from medirl.variant import Variant, resolve_variant, not_applicable_reason

BASE = {"state_dims": ["x", "y", "z"], "hidden_sizes": [4096, 2048], "activation": "relu", "loss": "maxent",
        "learning_rate": 0.001, "batch_size": 32, "epochs": 10, "patience": 3, "n_samples": 20}


def test_defaults_are_the_papers():
    v = resolve_variant({}, {}, "ablations.original")
    assert v.model.hidden_sizes == (4096, 2048) and v.model.activation == "relu" and v.model.architecture == "dense"
    assert v.train.learning_rate == 0.001 and v.train.batch_size == 32 and v.train.epochs == 50
    assert v.train.loss == "maxent" and 0 < v.train.gamma < 1
    assert v.features.state_dims == ("x", "y", "z") and v.predict.n_samples == 20


def test_routing_each_key_to_its_concept():
    v = resolve_variant(BASE, {"hidden_sizes": [4096], "gamma": 1.0, "cells_side": 4, "sam_sectors": 6},
                        "ablations.mix")
    assert v.model.hidden_sizes == (4096,)
    assert v.train.gamma == 1.0 and v.train.epochs == 10
    assert v.lattice.cells_side == 4 and v.features.sam_sectors == 6
    assert v.requires_z
    assert not resolve_variant(BASE, {"state_dims": ["x", "y"]}, "a").requires_z


def test_unknown_key_names_where_and_key():
    with pytest.raises(ValueError, match=r"ablations\.typo\.hiden_sizes"):
        resolve_variant(BASE, {"hiden_sizes": [10]}, "ablations.typo")
    with pytest.raises(ValueError, match=r"base\.bogus"):
        resolve_variant({**BASE, "bogus": 1}, {}, "ablations.x")


@pytest.mark.parametrize("key, value", [
    ("activation", "tanh"), ("gamma", 0.0), ("gamma", 1.5), ("loss", "l1"), ("batch_size", 0),
    ("batch_size", True), ("epochs", 2.5), ("hidden_sizes", "4096"), ("state_dims", ["x", "w"]),
    ("state_dims", ["z"]), ("channels", ["coords", "velocity"]), ("sam_ring_edges", [1.0, 0.5]),
    ("min_cell_size", 0), ("architecture", "conv"), ("learning_rate", float("nan")),
])
def test_bad_values_name_the_key(key, value):
    with pytest.raises(ValueError, match=rf"ablations\.bad\.{key}"):
        resolve_variant(BASE, {key: value}, "ablations.bad")


def test_round_trip_through_json():
    v = resolve_variant(BASE, {"activation": "leaky_relu", "state_dims": ["x", "y"]}, "a")
    again = Variant.from_dict(json.loads(json.dumps(v.to_dict())))
    assert again == v


def test_concept_from_dict_checks():
    assert LatticeConfig.from_dict({"cells_forward": 14}).cells_forward == 14
    assert FeatureConfig.from_dict({"sam_ring_edges": [1, 2]}).sam_ring_edges == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"model\.width"):
        ModelConfig.from_dict({"width": 3})
    with pytest.raises(ValueError, match=r"x\.patience"):
        TrainConfig.from_dict({"patience": 0}, where="x")
    with pytest.raises(ValueError, match=r"variant: unknown section"):
        Variant.from_dict({"optimiser": {}})


def test_for_data_drops_z_only_where_the_data_has_none():
    v = resolve_variant(BASE, {}, "ablations.original")
    assert v.for_data(True) is v
    flat = v.for_data(False)
    assert flat.features.state_dims == tuple(d for d in v.features.state_dims if d != "z")
    assert not flat.requires_z
    assert flat.model == v.model and flat.train == v.train


def test_removing_z_is_void_only_on_data_without_z():
    variants = {
        "original": resolve_variant(BASE, {}, "ablations.original"),
        "no_state_dim": resolve_variant(BASE, {"state_dims": ["x", "y"]}, "ablations.no_state_dim"),
        "no_discount": resolve_variant(BASE, {"gamma": 1.0}, "ablations.no_discount"),
    }
    reason = not_applicable_reason("no_state_dim", variants, "original", has_z=False, dataset="eth_ucy")
    assert reason is not None and "eth_ucy" in reason
    assert not_applicable_reason("no_state_dim", variants, "original", has_z=True, dataset="thor") is None
    assert not_applicable_reason("no_discount", variants, "original", has_z=False, dataset="eth_ucy") is None
    assert not_applicable_reason("original", variants, "original", has_z=False, dataset="eth_ucy") is None


def test_a_bad_base_value_is_reported_under_base():
    with pytest.raises(ValueError, match=r"^base\.patience: expected an integer"):
        resolve_variant({**BASE, "patience": "three"}, {}, "ablations.no_discount")
    with pytest.raises(ValueError, match=r"^ablations\.fast\.learning_rate: expected a finite number"):
        resolve_variant(BASE, {"learning_rate": "fast"}, "ablations.fast")


def test_docstring_key_table_lists_every_field_of_every_concept():
    import dataclasses

    from medirl import variant

    rows = re.findall(r"^``(\w+Config)``\s+(.+)$", variant.__doc__, flags=re.M)
    table = {name: [k.strip() for k in keys.split(",")] for name, keys in rows}
    assert table == {c.__name__: [f.name for f in dataclasses.fields(c)] for c in variant.CONCEPTS.values()}
