"""Windows container, subsets, and config validation (errors name the key)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from medirl.data import DatasetConfig, SplitData, SubsetConfig, Windows, load_datasets, select_subset
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def windows(n: int, m: int = 2, scene: str = "s", has_z: bool = False) -> Windows:
    d = 3 if has_z else 2
    rng = np.random.default_rng(n)
    nb = rng.normal(size=(n, m, 8, d))
    nb[:, m - 1:] = np.nan  # last slot is padding
    return Windows(obs=rng.normal(size=(n, 8, d)), fut=rng.normal(size=(n, 12, d)), neighbours=nb,
                   window_id=np.array([f"{scene}:{i}:1" for i in range(n)]), scene=np.full(n, scene), dt=0.4,
                   has_z=has_z)


def split(n_train=300, n_val=60, n_test=90) -> SplitData:
    return SplitData(train=windows(n_train), val=windows(n_val), test=windows(n_test))


def test_windows_take_concat_save_load(tmp_path):
    a, b = windows(5, m=3), windows(4, m=5, scene="t")
    c = Windows.concat([a, b])
    assert len(c) == 9 and c.neighbours.shape == (9, 5, 8, 2)
    assert np.isnan(c.neighbours[:5, 3:]).all()
    np.testing.assert_array_equal(c.neighbours[5:], b.neighbours)
    t = c.take([6, 1])
    assert list(t.window_id) == ["t:1:1", "s:1:1"] and t.neighbours.shape[1] == 4  # trimmed to the max present
    t.save(tmp_path / "w.npz")
    back = Windows.load(tmp_path / "w.npz")
    for name in ("obs", "fut", "neighbours", "window_id", "scene"):
        np.testing.assert_array_equal(getattr(back, name), getattr(t, name))
    assert back.dt == 0.4 and back.has_z is False
    with pytest.raises(ValueError, match="differ in dt or has_z"):
        Windows.concat([a, windows(2, has_z=True)])
    with pytest.raises(ValueError, match=r"Windows.fut: expected shape"):
        Windows(obs=a.obs, fut=a.fut[:, :5], neighbours=a.neighbours, window_id=a.window_id, scene=a.scene,
                dt=0.4, has_z=False)


def test_seed_scale_is_reproducible_and_seed_dependent():
    sd = split()
    cfg = SubsetConfig.from_dict("seed_scale", "subsets.seed_scale")
    one, again, other = select_subset(sd, cfg, 1), select_subset(sd, cfg, 1), select_subset(sd, cfg, 2)
    assert (len(one.train), len(one.val), len(one.test)) == (100, 40, 40)
    np.testing.assert_array_equal(one.train.window_id, again.train.window_id)
    assert set(one.train.window_id) != set(other.train.window_id)
    assert set(one.test.window_id) != set(other.test.window_id)
    assert len(set(one.train.window_id)) == 100  # without replacement


def test_full_custom_and_capped_sizes():
    sd = split()
    full = select_subset(sd, SubsetConfig.from_dict(None, "subsets.full"), 0)
    assert (len(full.train), len(full.val), len(full.test)) == (300, 60, 90)
    cfg = SubsetConfig.from_dict({"train": 250, "val": None, "test": 500}, "subsets.big")
    assert cfg.name == "big"
    got = select_subset(sd, cfg, 3)
    assert (len(got.train), len(got.val), len(got.test)) == (250, 60, 90)  # larger than the part = all


@pytest.mark.parametrize("d, message", [
    ({"train": 0}, r"subsets.x.train: expected a positive integer"),
    ({"training": 10}, r"subsets.x.training: unknown key; allowed: \['score_on', 'test', 'train', 'val'\]"),
    ("tiny", r"subsets.x: unknown built-in subset 'tiny'"),
    ([1, 2], r"subsets.x: expected a mapping"),
])
def test_subset_config_errors(d, message):
    with pytest.raises(ValueError, match=message):
        SubsetConfig.from_dict(d, "subsets.x")


def test_empty_part_is_an_error_naming_the_subset():
    sd = SplitData(train=windows(5), val=windows(0, m=1), test=windows(5))
    with pytest.raises(ValueError, match=r"subsets.seed_scale: the val set of the split is empty"):
        select_subset(sd, SubsetConfig.from_dict("seed_scale", "subsets.seed_scale"), 0)


def test_shipped_dataset_config_parses():
    with open(REPO / "config" / "datasets.yaml") as fh:
        cfgs = load_datasets(yaml.safe_load(fh)["datasets"])
    benchmark = {"eth", "hotel", "univ", "zara1", "zara2"}
    assert set(cfgs["eth_ucy"].splits) == benchmark | {f"{s}_loso" for s in benchmark}
    assert set(cfgs["thor_magni"].splits) == {"scenario5"}
    assert cfgs["thor_magni"].has_z and not cfgs["eth_ucy"].has_z
    assert all(f.url.startswith("https://raw.githubusercontent.com/") for c in cfgs.values() for f in c.files)


def _entry(**over):
    d = {"root": "r", "files": [{"path": "a.csv", "url": "u", "sha256": "0" * 64}], "scenes": ["a"],
         "parts": {"all": "{scene}.csv"},
         "format": {"columns": {"time": "t", "id": "i", "x": "x", "y": "y"}, "native_dt": 0.4},
         "splits": {"s": {"kind": "random", "seed": 0}}}
    d.update(over)
    return d


@pytest.mark.parametrize("over, message", [
    ({"colour": 1}, r"datasets.d.colour: unknown key; allowed: \['description', 'files'"),
    ({"format": {"columns": {"time": "t", "id": "i", "x": "x", "y": "y"}, "native_dt": 0.4, "unit": "ft"}},
     r"datasets.d.format.unit: expected one of m, cm, mm, px"),
    ({"format": {"columns": {"time": "t", "id": "i", "x": "x", "y": "y"}, "native_dt": 0.4, "unit": "px"}},
     r"datasets.d.format.pixel_scale: required"),
    ({"format": {"columns": {"frame": 0, "id": 1, "x": 2, "y": 3}, "native_dt": 0.4, "header": False}},
     r"datasets.d.format.frame_dt: required"),
    ({"format": {"columns": {"time": "t", "frame": "f", "id": "i", "x": "x", "y": "y"}, "native_dt": 0.4}},
     r"datasets.d.format.columns: give exactly one of 'time'"),
    ({"format": {"columns": {"time": "t", "id": "i", "x": "x", "y": "y"}, "native_dt": 0.4, "header": False}},
     r"datasets.d.format.columns.id: without a header, columns are 0-based indices, got 'i'"),
    ({"format": {"columns": {"time": "t", "id": "i", "x": "x", "y": "y"}, "native_dt": -1}},
     r"datasets.d.format.native_dt: expected a positive number"),
    ({"parts": {"all": "{scene}.txt"}}, r"datasets.d.parts.all: file 'a.txt' \(scene a\) is not listed"),
    ({"splits": {"s": {"kind": "leave_out", "test_scenes": ["b"]}}},
     r"datasets.d.splits.s.train_part: part 'train' is not defined in parts \(\['all'\]\)"),
    ({"splits": {"s": {"kind": "random"}}}, r"datasets.d.splits.s.seed: required key is missing"),
    ({"splits": {"s": {"kind": "kfold"}}}, r"datasets.d.splits.s.kind: expected one of leave_out, random, got 'kfold'"),
    ({"files": [{"path": "a.csv", "url": "u", "sha256": "xyz"}]}, r"datasets.d.files\[0\].sha256: expected 64 hex"),
    ({"windowing": "chunks"}, r"datasets.d.windowing: expected one of"),
    ({"neighbours": "thor_recordings"}, r"datasets.d.neighbours: thor_recordings needs format.columns.agent"),
])
def test_dataset_config_errors_name_the_key(over, message):
    with pytest.raises(ValueError, match=message):
        DatasetConfig.from_dict(_entry(**over), "datasets.d")


def test_score_on_val_scores_the_validation_windows_and_draws_no_test_window():
    sd = SplitData(train=windows(300, scene="tr"), val=windows(60, scene="va"), test=windows(90, scene="te"))
    cfg = SubsetConfig.from_dict({"train": 50, "val": 20, "score_on": "val"}, "subsets.tune")
    draw = select_subset(sd, cfg, 0)
    assert len(draw.test) == 20 and set(draw.test.window_id) == set(draw.val.window_id)
    assert set(draw.test.window_id) <= set(sd.val.window_id)
    every_id = {w for _, part in draw.items() for w in part.window_id}
    assert not every_id & set(sd.test.window_id)               # no test window anywhere in the draw
    assert select_subset(sd, SubsetConfig.from_dict({"train": 50, "val": 20}, "subsets.b"), 0).test.window_id[0] \
        .startswith("te:")                                     # the default still scores test windows


def test_score_on_errors_name_the_key():
    with pytest.raises(ValueError, match=r"subsets\.tune\.score_on: expected one of \['test', 'val'\]"):
        SubsetConfig.from_dict({"train": 5, "score_on": "train"}, "subsets.tune")
    with pytest.raises(ValueError, match=r"subsets\.tune\.test: a subset scored on val draws no test windows"):
        SubsetConfig.from_dict({"train": 5, "val": 5, "test": 5, "score_on": "val"}, "subsets.tune")
    with pytest.raises(ValueError, match=r"subsets\.tune\.val: expected a positive integer"):
        SubsetConfig.from_dict({"train": 5, "val": 0, "score_on": "val"}, "subsets.tune")
