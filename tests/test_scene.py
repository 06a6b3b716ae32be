"""Scene maps (medirl.scene): the projection convention against the measured walkable shares."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import MIRROR
from medirl.data import load_datasets
from medirl.data.config import SceneMapConfig
from medirl.scene import DISTANCE_CAP, load_scene_map, load_scene_maps, scene_channels, walkable_fraction

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.data("eth_ucy_scenes", "eth_ucy_sgan_split")

# shared/data/README.md, "eth_ucy_scenes": share of SGAN points on walkable pixels with the
# stated convention, and the mask's own walkable area (what a wrong convention lands near).
MEASURED = [("biwi_eth", 0.968, 0.339), ("biwi_hotel", 0.974, 0.591), ("students001", 0.991, 0.940),
            ("students003", 0.999, 0.940), ("crowds_zara01", 0.996, 0.659), ("crowds_zara02", 0.991, 0.581)]


@pytest.fixture(scope="module")
def eth_ucy():
    datasets = load_datasets(yaml.safe_load((REPO / "config/datasets.yaml").read_text())["datasets"])
    return datasets["eth_ucy"]


@pytest.fixture(scope="module")
def maps(eth_ucy):
    return load_scene_maps(eth_ucy, MIRROR)


@pytest.mark.parametrize(("scene", "share", "area"), MEASURED)
def test_sgan_points_land_on_walkable_pixels_as_measured(maps, scene, share, area):
    points = np.loadtxt(MIRROR / "eth_ucy_sgan_split/all_data" / f"{scene}.txt")[:, 2:4]
    assert walkable_fraction(maps[scene], points) == pytest.approx(share, abs=0.005)


def test_the_other_pixel_order_lands_near_the_mask_area(eth_ucy):
    """Swapping row and column is the classic bug; it lands far below the measured share."""
    context = eth_ucy.scene_context
    for name, scene in (("eth", "biwi_eth"), ("zara1", "crowds_zara01")):
        cfg = context.maps[name]
        swapped = SceneMapConfig(cfg.mask, cfg.homography, "col_row" if cfg.pixel_order == "row_col" else "row_col")
        points = np.loadtxt(MIRROR / "eth_ucy_sgan_split/all_data" / f"{scene}.txt")[:, 2:4]
        assert walkable_fraction(load_scene_map(swapped, MIRROR / context.root), points) < 0.9


def test_channels_and_the_unknown_scene(maps):
    points = np.loadtxt(MIRROR / "eth_ucy_sgan_split/all_data/crowds_zara01.txt")[:200, 2:4]
    xy = np.stack([points, points + 100.0])  # the second window's points lie far off the image
    out = scene_channels(xy, np.array(["crowds_zara01", "uni_examples"]), maps)
    assert out.shape == (2, 200, 3)
    walkable, distance, known = out[0].T
    assert known.all() and walkable.mean() > 0.95
    assert np.all((distance > 0) == (walkable > 0)) and np.abs(distance).max() <= DISTANCE_CAP
    np.testing.assert_array_equal(out[1], 0.0)  # uni_examples has no map: unknown
    with pytest.raises(ValueError, match="no entry in the dataset's scene_of"):
        scene_channels(xy, np.array(["crowds_zara01", "typo"]), maps)


def test_a_bad_scene_context_names_the_key(eth_ucy):
    entry = yaml.safe_load((REPO / "config/datasets.yaml").read_text())["datasets"]["eth_ucy"]
    entry["scene_context"]["scene_of"]["biwi_eth"] = "nowhere"
    with pytest.raises(ValueError, match=r"scene_context\.scene_of\.biwi_eth: no map named 'nowhere'"):
        load_datasets({"eth_ucy": entry})
    entry["scene_context"]["scene_of"].pop("biwi_eth")
    with pytest.raises(ValueError, match="scenes without an entry"):
        load_datasets({"eth_ucy": entry})
