"""The data layer on the real shared files reproduces the Social-GAN protocol numbers.

Constant velocity on the five ETH/UCY test sets: n_windows exactly, ADE/FDE and
NL-ADE within 0.001 m of the values measured under the exact Social-GAN protocol
(MISSION.md). Needs the data mirror (conftest.MIRROR).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import MIRROR
from medirl.baselines import constant_velocity
from medirl.data import load_datasets, load_split
from medirl.data.splits import load_part
from medirl.metrics import per_window_errors, summarise

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.data("eth_ucy_sgan_split", "thor_magni")

# split: (n_windows, ADE, FDE, NL-ADE) of constant velocity, MISSION.md
PUBLISHED_CV = {
    "eth": (181, 0.995, 2.234, 1.088),
    "hotel": (1053, 0.323, 0.617, 0.398),
    "univ": (24334, 0.524, 1.165, 0.611),
    "zara1": (2253, 0.431, 0.960, 0.455),
    "zara2": (5833, 0.326, 0.728, 0.581),
}


@pytest.fixture(scope="module")
def datasets():
    with open(REPO / "config" / "datasets.yaml") as fh:
        return load_datasets(yaml.safe_load(fh)["datasets"])


@pytest.mark.parametrize("split", sorted(PUBLISHED_CV))
def test_constant_velocity_reproduces_social_gan_protocol(datasets, split):
    test = load_part(datasets["eth_ucy"], split, "test", MIRROR, log=lambda m: None)
    n, ade, fde, nl_ade = PUBLISHED_CV[split]
    s = summarise(per_window_errors(constant_velocity(test.obs), test.fut, window_id=test.window_id))
    assert s["n_windows"] == n
    assert abs(s["ade"] - ade) <= 0.001 + 1e-9
    assert abs(s["fde"] - fde) <= 0.001 + 1e-9
    assert abs(s["nl_ade"] - nl_ade) <= 0.001 + 1e-9
    assert len(set(test.window_id)) == n


def test_eth_window_matches_raw_file(datasets):
    """Spot checks against the raw file: obs/fut are the ped's 20 rows at 20 consecutive frames of the
    frame list; neighbours are the other peds seen in the 8 observed frames, NaN where absent."""
    test = load_part(datasets["eth_ucy"], "eth", "test", MIRROR, log=lambda m: None)
    raw = np.loadtxt(MIRROR / "eth_ucy_sgan_split" / "all_data" / "biwi_eth.txt")
    frames = np.unique(raw[:, 0])
    for i in (0, 77, len(test) - 1):
        _check_window(test, i, raw, frames)


def _check_window(test, i, raw, frames):
    _, first, ped = test.window_id[i].split(":")
    ped = float(ped)
    start = int(np.searchsorted(frames, float(first)))
    mine = raw[raw[:, 1] == ped]
    want = np.stack([mine[mine[:, 0] == f][0, 2:4] for f in frames[start:start + 20]])
    np.testing.assert_array_equal(np.concatenate([test.obs[i], test.fut[i]]), want)
    # neighbours: every other ped seen in the 8 observed frames, positions at those frames
    obs_frames = frames[start:start + 8]
    others = sorted({p for f in obs_frames for p in raw[raw[:, 0] == f, 1]} - {ped}, key=lambda p: str(p))
    nb = test.neighbours[i]
    assert (~np.isnan(nb[..., 0]).all(axis=1)).sum() == len(others)
    for j, p in enumerate(others):
        for k, f in enumerate(obs_frames):
            row = raw[(raw[:, 0] == f) & (raw[:, 1] == p)]
            if len(row):
                np.testing.assert_array_equal(nb[j, k], row[0, 2:4])
            else:
                assert np.isnan(nb[j, k]).all()


def test_full_leave_out_split(datasets):
    """univ (smallest training set): train/val from the other scenes' train/ and val/ files."""
    split = load_split(datasets["eth_ucy"], "univ", MIRROR, log=lambda m: None)
    assert (len(split.train), len(split.val), len(split.test)) == (9231, 2708, 24334)
    assert not any(s.startswith("students") for s in split.train.scene)
    assert set(split.train.scene) == set(split.val.scene) == {
        "biwi_eth", "biwi_hotel", "crowds_zara01", "crowds_zara02", "crowds_zara03", "uni_examples"}
    assert set(split.test.scene) == {"students001", "students003"}


def test_thor_magni_tracklet_windows(datasets, tmp_path):
    cfg = datasets["thor_magni"]
    logs = []
    split = load_split(cfg, "scenario5", MIRROR, cache_dir=tmp_path, log=logs.append)
    sizes = {k: len(w) for k, w in split.items()}
    assert sum(sizes.values()) == 502 and sizes["test"] == 151 and sizes["val"] == round(0.1 * 351)
    assert not any("dropped" in m for m in logs)  # Scenario_5 has no >10 m/s glitch
    ids = {k: {w.rsplit(":", 1)[1] for w in s.window_id} for k, s in split.items()}
    assert not (ids["train"] & ids["test"]) and not (ids["train"] & ids["val"]) and not (ids["val"] & ids["test"])
    df = pd.read_csv(MIRROR / "thor_magni" / "Scenario_5.csv")
    w = split.test
    assert w.has_z and w.obs.shape[1:] == (8, 3)
    # each window is its tracklet's 20 rows: first 8 observed, last 12 future
    for i in range(0, len(w), 37):
        rows = df[df.tracklet_id == float(w.window_id[i].rsplit(":", 1)[1])][["x", "y", "z"]].to_numpy()
        np.testing.assert_allclose(np.concatenate([w.obs[i], w.fut[i]]), rows)
    # neighbours are the other helmets of the same recording: at most 4, never the walker itself
    nb = w.neighbours
    assert nb.shape[1] <= 4
    dist = np.linalg.norm(nb[..., :2] - w.obs[:, None, :, :2], axis=-1)
    assert np.nanmin(dist) > 0.2
    # the split is fixed by the split seed; the second load comes from the cache, identical
    again = load_split(cfg, "scenario5", MIRROR, cache_dir=tmp_path, log=logs.append)
    assert "loaded cached" in logs[-1]
    for (_, a), (_, b) in zip(split.items(), again.items()):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.neighbours, b.neighbours)
        np.testing.assert_array_equal(a.window_id, b.window_id)
    fresh = load_split(cfg, "scenario5", MIRROR, log=lambda m: None)
    np.testing.assert_array_equal(fresh.test.window_id, w.window_id)
