"""The report's scene figures (medirl.report.scene_figures): pixel scaling onto the reference
frame, the windows drawn, and both PNGs from a (small, untrained) network."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from conftest import MIRROR
from factories import run_record
from medirl.blend import GRID, BlendFit
from medirl.data import load_datasets
from medirl.data.splits import load_split
from medirl.data.windows import SplitData
from medirl.features import channel_names
from medirl.lattice import build_lattice
from medirl.model import build_reward_net
from medirl.report.config import SCENE_FIGURES
from medirl.report.scene_figures import MIN_TRAVEL, draw_scene_figures, load_reference_frames, pick_windows
from medirl.scene import load_scene_maps
from medirl.train import TrainedModel
from medirl.variant import resolve_variant

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.data("eth_ucy_scenes", "eth_ucy_sgan_split")


@pytest.fixture(scope="module")
def eth_ucy():
    return load_datasets(yaml.safe_load((REPO / "config/datasets.yaml").read_text())["datasets"])["eth_ucy"]


@pytest.fixture(scope="module")
def maps(eth_ucy):
    return load_scene_maps(eth_ucy, MIRROR)


@pytest.fixture(scope="module")
def frames(eth_ucy, maps):
    return load_reference_frames(eth_ucy, MIRROR, maps)


def _world(homography_file: Path, row: float, col: float) -> np.ndarray:
    """World point of a zara mask pixel: the UCY homographies read (col, row) (shared/data README)."""
    h = np.loadtxt(homography_file)
    p = h @ np.array([col, row, 1.0])
    return p[:2] / p[2]


def test_zara2_world_points_land_on_the_reference_frame_scaled_per_axis(maps, frames):
    scene_map, frame = maps["crowds_zara02"], frames["crowds_zara02"]
    # zara2's mask is 736 x 640 pixels, its reference frame 720 x 576 (shared/data README).
    assert scene_map.walkable.shape == (640, 736) and frame.image.shape == (576, 720, 3)
    for row, col in ((600.0, 700.0), (320.0, 368.0), (40.0, 15.0)):
        world = _world(MIRROR / "eth_ucy_scenes/homography/zara2.txt", row, col)
        assert np.allclose(scene_map.pixels(world), (row, col))  # on the mask: the pixel itself
        ref_row, ref_col = frame.pixels(scene_map, world)
        assert ref_row == pytest.approx(row * 576 / 640, abs=1e-6)
        assert ref_col == pytest.approx(col * 720 / 736, abs=1e-6)
    # A world point at mask pixel (600, 700) is drawn at frame pixel (540, 684.8), not 60 rows lower.
    assert frame.pixels(scene_map, _world(MIRROR / "eth_ucy_scenes/homography/zara2.txt", 600.0, 700.0)) == (
        pytest.approx(540.0), pytest.approx(700.0 * 720 / 736))


def test_same_size_frames_are_not_rescaled_and_unmapped_scenes_have_none(maps, frames):
    assert frames["crowds_zara01"].scale == (1.0, 1.0) and frames["biwi_eth"].scale == (1.0, 1.0)
    assert frames["crowds_zara02"].scale == pytest.approx((576 / 640, 720 / 736))
    assert frames["crowds_zara03"] is frames["crowds_zara02"]  # one frame per map, shared by its scenes
    assert frames["uni_examples"] is None and maps["uni_examples"] is None


@pytest.fixture(scope="module")
def zara1(eth_ucy) -> SplitData:
    split = load_split(eth_ucy, "zara1", MIRROR, log=lambda _: None)
    return SplitData(train=split.train.take(np.arange(0, len(split.train), 50)), val=split.val.take(np.arange(8)),
                     test=split.test)


def test_pick_windows_spreads_over_moving_mapped_windows(zara1, frames):
    rows = pick_windows(zara1.test, frames, 4)
    assert len(rows) == 4 and np.array_equal(rows, pick_windows(zara1.test, frames, 4))  # deterministic
    travel = np.linalg.norm(zara1.test.fut[rows, -1, :2] - zara1.test.obs[rows, -1, :2], axis=-1)
    assert (travel >= MIN_TRAVEL).all() and rows[-1] - rows[0] > len(zara1.test) // 2
    no_frames = {scene: None for scene in frames}
    with pytest.raises(ValueError, match="none of the .* test windows has a reference frame"):
        pick_windows(zara1.test, no_frames, 4)


def test_draw_scene_figures_writes_both_pngs(zara1, maps, frames, tmp_path):
    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    variant = resolve_variant(config["base"], config["ablations"]["extended"], "ablations.extended").for_data(False)
    lattice = build_lattice(variant.lattice)
    names = channel_names(variant.features)
    torch.manual_seed(0)
    net = build_reward_net(variant.model, len(names), lattice.coords, len(lattice.actions))
    fit = BlendFit(weight=0.5, grid=GRID, val_ade=tuple(1.0 for _ in GRID), n_val=1, seconds=0.0)  # cv_blend: fit
    model = TrainedModel(net=net.eval(), lattice=lattice,
                         record=run_record(variant=variant, channel_names=tuple(names), n_states=lattice.n_states,
                                           cv_blend_fit=fit if variant.predict.fits_cv_blend else None))
    out = {name: tmp_path / f"{name}.png" for name in SCENE_FIGURES}
    rows = draw_scene_figures(model, zara1, maps, frames, seed=0, device=torch.device("cpu"),
                              n_windows=2, out=out, title="untrained")
    assert len(rows) == 2
    for path in out.values():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    with pytest.raises(ValueError, match=r"no output path for \['scene_reward'\]"):
        draw_scene_figures(model, zara1, maps, frames, seed=0, device=torch.device("cpu"), n_windows=1,
                           out={"scene_forecasts": out["scene_forecasts"]}, title="x")
