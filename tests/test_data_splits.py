"""leave_out splits whose validation set is carved from the training scenes by track
(``val_fraction``), on real ETH/UCY files used as a dataset whose scenes have one file each."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from medirl.data import DatasetConfig, load_datasets, load_split
from medirl.data.splits import load_part

REPO = Path(__file__).resolve().parents[1]
SCHEMA = yaml.safe_load((REPO / "workflow" / "schemas" / "dataset.schema.yaml").read_text())
QUIET = {"log": lambda m: None}
SCENES = ["biwi_hotel", "crowds_zara01", "uni_examples"]


def one_file_entry(split: dict) -> dict:
    """The ETH/UCY ``all_data`` files of three scenes as a dataset with one file per scene."""
    shipped = load_datasets(yaml.safe_load((REPO / "config" / "datasets.yaml").read_text())["datasets"])["eth_ucy"]
    files = [dataclasses.asdict(shipped.file_entry(f"all_data/{s}.txt")) for s in SCENES]
    fmt = yaml.safe_load((REPO / "config" / "datasets.yaml").read_text())["datasets"]["eth_ucy"]["format"]
    return {"root": shipped.root, "files": files, "scenes": SCENES, "parts": {"all": "all_data/{scene}.txt"},
            "format": fmt, "splits": {"held_out": split}}


CARVED = {"kind": "leave_out", "test_scenes": ["biwi_hotel"], "test_part": "all", "train_part": "all",
          "val_fraction": 0.2, "val_seed": 7}


def tracks(windows) -> set[str]:
    """``scene:pedestrian`` of every window (window id = ``scene:first_time:track``)."""
    return {f"{w.split(':')[0]}:{w.split(':')[2]}" for w in windows.window_id}


@pytest.fixture(scope="module")
def carved(data_mirror):
    cfg = DatasetConfig.from_dict(one_file_entry(CARVED), "datasets.one_file")
    return cfg, load_split(cfg, "held_out", data_mirror, **QUIET)


def test_val_is_carved_by_track_from_the_training_scenes(carved, data_mirror):
    cfg, split = carved
    assert tracks(split.train).isdisjoint(tracks(split.val))  # no pedestrian in both
    assert set(split.test.scene) == {"biwi_hotel"}
    assert set(split.train.scene) == set(split.val.scene) == {"crowds_zara01", "uni_examples"}
    # every window of the training scenes lands in exactly one of train and val
    whole = dict(CARVED, val_fraction=None, val_seed=None, val_part="all")
    everything = load_part(DatasetConfig.from_dict(one_file_entry({k: v for k, v in whole.items() if v is not None}),
                                                   "datasets.one_file"), "held_out", "train", data_mirror, **QUIET)
    assert len(split.train) > 0 and len(split.val) > 0
    assert sorted([*split.train.window_id, *split.val.window_id]) == sorted(everything.window_id)
    n_tracks = len(tracks(everything))
    assert len(tracks(split.val)) == round(0.2 * n_tracks)


def test_same_seed_same_split_other_seed_other_split(carved, data_mirror):
    cfg, split = carved
    again = load_split(DatasetConfig.from_dict(one_file_entry(CARVED), "datasets.one_file"), "held_out",
                       data_mirror, **QUIET)
    for (_, a), (_, b) in zip(split.items(), again.items()):
        np.testing.assert_array_equal(a.window_id, b.window_id)
        np.testing.assert_array_equal(a.obs, b.obs)
    other = load_split(DatasetConfig.from_dict(one_file_entry({**CARVED, "val_seed": 8}), "datasets.one_file"),
                       "held_out", data_mirror, **QUIET)
    assert tracks(other.val) != tracks(split.val)
    np.testing.assert_array_equal(other.test.window_id, split.test.window_id)  # test set untouched


def test_load_part_gives_the_same_carved_parts(carved, data_mirror):
    cfg, split = carved
    for role in ("train", "val"):
        np.testing.assert_array_equal(load_part(cfg, "held_out", role, data_mirror, **QUIET).window_id,
                                      getattr(split, role).window_id)


@pytest.mark.parametrize("over, message", [
    ({"val_fraction": 1.5}, r"datasets.d.splits.held_out.val_fraction: expected a fraction in \(0, 1\), got 1.5"),
    ({"val_fraction": 0}, r"datasets.d.splits.held_out.val_fraction: expected a fraction in \(0, 1\), got 0"),
    ({"val_fraction": "a fifth"}, r"datasets.d.splits.held_out.val_fraction: expected a finite number"),
    ({"val_seed": None}, r"datasets.d.splits.held_out.val_seed: required with val_fraction"),
    ({"val_seed": -1}, r"datasets.d.splits.held_out.val_seed: expected a non-negative integer"),
    ({"val_part": "all"}, r"datasets.d.splits.held_out.val_part: give val_part or val_fraction, not both"),
    ({"val_fraction": None}, r"datasets.d.splits.held_out.val_seed: only allowed with val_fraction"),
])
def test_bad_val_fraction_settings_name_the_key(over, message):
    split = {k: v for k, v in {**CARVED, **over}.items() if v is not None}
    with pytest.raises(ValueError, match=message):
        DatasetConfig.from_dict(one_file_entry(split), "datasets.d")
    if "finite" not in message:  # the JSON schema of the workflow config rejects them too
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(one_file_entry(split), SCHEMA)


def test_schema_accepts_the_carved_split_and_the_shipped_entries():
    jsonschema.validate(one_file_entry(CARVED), SCHEMA)
    for entry in yaml.safe_load((REPO / "config" / "datasets.yaml").read_text())["datasets"].values():
        jsonschema.validate(copy.deepcopy(entry), SCHEMA)


def shipped_eth_ucy() -> DatasetConfig:
    return load_datasets(yaml.safe_load((REPO / "config" / "datasets.yaml").read_text())["datasets"])["eth_ucy"]


BENCHMARK_SPLITS = ("eth", "hotel", "univ", "zara1", "zara2")


def test_shipped_eth_ucy_splits_keep_their_val_files():
    shipped = shipped_eth_ucy()
    assert {shipped.splits[s].val_part for s in BENCHMARK_SPLITS} == {"val"}
    assert all(shipped.splits[s].val_scenes == () for s in BENCHMARK_SPLITS)
    assert all(s.val_fraction is None and s.val_seed is None for s in shipped.splits.values())


def test_shipped_leave_one_scene_out_splits_hold_out_the_next_benchmark_scene():
    """Each ``<split>_loso`` keeps its benchmark split's test scenes and holds out the next
    benchmark split's test scenes (eth, hotel, univ, zara1, zara2, eth), whose val/ files alone
    validate, so every benchmark scene validates once."""
    shipped = shipped_eth_ucy()
    for split, following in zip(BENCHMARK_SPLITS, BENCHMARK_SPLITS[1:] + BENCHMARK_SPLITS[:1]):
        loso = shipped.splits[f"{split}_loso"]
        assert loso.test_scenes == shipped.splits[split].test_scenes and loso.test_part == "all"
        assert loso.val_scenes == shipped.splits[following].test_scenes and loso.val_part == "val"


def test_leave_one_scene_out_validation_is_a_scene_the_training_set_lacks(data_mirror):
    """``eth_loso``: its validation windows are exactly the hotel scene's windows of the eth
    split's validation set, and its training windows the eth split's without the hotel scene's."""
    shipped = shipped_eth_ucy()
    for role in ("train", "val"):
        loso = load_part(shipped, "eth_loso", role, data_mirror, **QUIET)
        full = load_part(shipped, "eth", role, data_mirror, **QUIET)
        hotel = full.scene == "biwi_hotel"
        kept = full.take(np.flatnonzero(hotel if role == "val" else ~hotel))
        assert 0 < len(loso) < len(full)
        np.testing.assert_array_equal(loso.window_id, kept.window_id)
        np.testing.assert_array_equal(loso.fut, kept.fut)
    test = load_part(shipped, "eth_loso", "test", data_mirror, **QUIET)
    np.testing.assert_array_equal(test.window_id, load_part(shipped, "eth", "test", data_mirror, **QUIET).window_id)


@pytest.mark.parametrize("over, message", [
    ({"val_scenes": ["biwi_hotel"]}, r"datasets.d.splits.held_out.val_scenes\[0\]: 'biwi_hotel' is a test scene"),
    ({"val_scenes": ["nowhere"]}, r"datasets.d.splits.held_out.val_scenes: unknown scene 'nowhere'"),
    ({"val_scenes": ["uni_examples", "uni_examples"]}, r"datasets.d.splits.held_out.val_scenes: duplicate scenes"),
    ({"val_scenes": ["crowds_zara01", "uni_examples"]}, r"datasets.d.splits.held_out: no scene is left for training"),
    ({"val_scenes": ["uni_examples"], "val_fraction": 0.2, "val_seed": 7},
     r"datasets.d.splits.held_out.val_scenes: give val_scenes or val_fraction, not both"),
])
def test_bad_val_scenes_name_the_key(over, message):
    split = {**{k: v for k, v in CARVED.items() if not k.startswith("val_")}, "val_part": "all", **over}
    if "val_fraction" in over:
        del split["val_part"]
    with pytest.raises(ValueError, match=message):
        DatasetConfig.from_dict(one_file_entry(split), "datasets.d")
    if "duplicate" in message or "not both" in message:  # the schema knows no scene names
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(one_file_entry(split), SCHEMA)


def test_schema_accepts_a_leave_one_scene_out_split():
    split = {**{k: v for k, v in CARVED.items() if not k.startswith("val_")}, "val_part": "all",
             "val_scenes": ["uni_examples"]}
    jsonschema.validate(one_file_entry(split), SCHEMA)
    assert DatasetConfig.from_dict(one_file_entry(split), "datasets.d").splits["held_out"].val_scenes == ("uni_examples",)
