"""Forecasts drawn over the scene, and one window's learned reward over the lattice.

Two figures of a kept model (config ``keep_models``) on a few test windows of one
ETH/UCY split (``report.scene_figure_split``):

``scene_forecasts``
    per window, over the scene's reference video frame: the 8 observed positions, the
    12 true future positions, the deterministic forecast and the K = 20 samples, each
    world point projected on the walkable mask (:meth:`medirl.scene.SceneMap.pixels`)
    and then scaled to the reference frame, whose pixel size can differ from the
    mask's (zara2: mask 736 × 640, frame 720 × 576): ``row_ref = row_mask ×
    rows_ref / rows_mask`` and ``col_ref = col_mask × cols_ref / cols_mask``
    (:class:`ReferenceFrame`). The panel title gives the window's ADE / FDE and its
    best-of-20 (per-agent minimum over its own K = 20 samples) beside that of each
    sampled baseline of the study (:func:`medirl.report.published.sampled_baselines`), fitted
    on the cell's training windows as in the study.
``scene_reward``
    the state reward ``R(s)`` of the first of those windows over the lattice cells, in
    the agent frame (metres along the observed heading and to its left; cell centres
    are ``lattice.coords × cell_size``), with the window's paths in the same frame.

The samples are forecast for the drawn windows only, so they are not the study's
samples of those windows (the generator is consumed in another order); the
deterministic forecast and the reward are the same.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless rendering inside Snakemake jobs; must precede pyplot

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from medirl import metrics, study  # noqa: E402
from medirl.data.config import DatasetConfig  # noqa: E402
from medirl.data.windows import SplitData, Windows  # noqa: E402
from medirl.features import compute_features  # noqa: E402
from medirl.fileio import atomic_write  # noqa: E402
from medirl.lattice import window_geometry  # noqa: E402
from medirl.forecasts import Forecast  # noqa: E402
from medirl.report.config import SCENE_FIGURES  # noqa: E402
from medirl.report.figures import figure_title  # noqa: E402
from medirl.baselines import BaselineSpec  # noqa: E402
from medirl.report.published import label, sampled_baselines  # noqa: E402
from medirl.scene import SceneMap, SceneMaps  # noqa: E402
from medirl.scoring import RunScore, baseline_forecast, score_run  # noqa: E402
from medirl.train import TrainedModel  # noqa: E402

__all__ = ["MIN_TRAVEL", "ReferenceFrame", "load_reference_frames", "pick_windows", "draw_scene_figures"]

MIN_TRAVEL = 2.0
"""Metres a window's true future must cover to be drawn (a standing pedestrian shows nothing)."""
CROP_MARGIN = 40.0
"""Reference-frame pixels around a window's points in its panel."""


@dataclass(frozen=True)
class ReferenceFrame:
    """A scene's RGB video frame and the scale from the mask's pixels onto it."""

    image: np.ndarray
    """uint8 (rows, cols, 3) the frame."""
    scale: tuple[float, float]
    """(frame rows / mask rows, frame cols / mask cols): the frame and the mask may differ in size."""

    def pixels(self, scene_map: SceneMap, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points ``(..., 2)`` -> fractional (row, col) of this frame (module docstring)."""
        row, col = scene_map.pixels(np.asarray(xy, dtype=np.float64))
        return row * self.scale[0], col * self.scale[1]


def _read_rgb(path: Path) -> np.ndarray:
    from PIL import Image  # pillow comes with matplotlib

    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the scene's reference frame as an image ({exc})") from exc


def load_reference_frames(dataset: DatasetConfig, data_dir: str | Path,
                          scene_maps: SceneMaps) -> dict[str, ReferenceFrame | None]:
    """Scene -> its reference frame scaled to its map (None: no map or no ``reference`` file).

    ``scene_maps`` is :func:`medirl.scene.load_scene_maps` of the same dataset; each
    frame is read once however many scenes share its map.
    """
    context = dataset.scene_context
    if context is None:
        raise ValueError(f"datasets.{dataset.name}.scene_context: the scene figures need the dataset's scene maps")
    frames: dict[str, ReferenceFrame | None] = {}
    for name, cfg in context.maps.items():
        scenes = [s for s, m in context.scene_of.items() if m == name]
        if cfg.reference is None or not scenes:
            continue
        image = _read_rgb(Path(data_dir) / context.root / cfg.reference)
        mask_rows, mask_cols = scene_maps[scenes[0]].walkable.shape
        frame = ReferenceFrame(image, (image.shape[0] / mask_rows, image.shape[1] / mask_cols))
        frames.update(dict.fromkeys(scenes, frame))
    return {scene: frames.get(scene) for scene in context.scene_of}


def pick_windows(test: Windows, frames: Mapping[str, ReferenceFrame | None], n: int) -> np.ndarray:
    """``n`` test rows evenly spread over the windows that can be drawn: a reference frame
    for their scene and a true future of at least :data:`MIN_TRAVEL` metres. Deterministic."""
    travel = np.linalg.norm(test.fut[:, -1, :2] - test.obs[:, -1, :2], axis=-1)
    drawable = np.array([frames.get(s) is not None for s in test.scene]) & (travel >= MIN_TRAVEL)
    rows = np.flatnonzero(drawable)
    if len(rows) == 0:
        raise ValueError(f"none of the {len(test)} test windows has a reference frame and a future of "
                         f">= {MIN_TRAVEL} m; scenes: {sorted(set(test.scene))}")
    return rows[np.unique(np.linspace(0, len(rows) - 1, min(n, len(rows))).round().astype(int))]


def _sampled_baselines(baselines: Mapping[str, BaselineSpec], data: SplitData, part: Windows, sampler: Mapping,
                       seed: int) -> dict[str, np.ndarray]:
    """Each sampled baseline's K samples ``(n, K, 12, 2)`` of ``part``, fitted on the cell's training windows."""
    return {b: baseline_forecast(baselines[b], data.train, part, sampler, seed)[0].samples
            for b in sampled_baselines(baselines)}


def _title(part: Windows, i: int, score: RunScore, baseline_samples: Mapping[str, np.ndarray]) -> str:
    """Window id, the model's ADE / FDE and best-of-K (its scored errors), and each sampled baseline's best-of-K."""
    row = score.errors.iloc[i]
    k = score.forecast.samples.shape[1]
    lines = [f"{part.window_id[i]}: ADE / FDE {row['ade']:.2f} / {row['fde']:.2f} m",
             f"best-of-{k} model: {row['ade_best20']:.2f} / {row['fde_best20']:.2f} m"]
    for name, samples in baseline_samples.items():
        best_ade, best_fde = metrics.best_of_k(samples[i:i + 1], part.fut[i:i + 1, :, :2])
        lines.append(f"best-of-{samples.shape[1]} {label(name).lower()}: {best_ade[0]:.2f} / {best_fde[0]:.2f} m")
    return "\n".join(lines)


def _forecast_panel(ax, frame: ReferenceFrame, scene_map: SceneMap, part: Windows, i: int, fc: Forecast,
                    title: str) -> None:
    """One window over its scene's reference frame, cropped around its points."""
    def project(xy):
        row, col = frame.pixels(scene_map, xy)
        return col, row  # imshow: x = column, y = row

    ax.imshow(frame.image)
    for sample in fc.samples[i]:
        ax.plot(*project(np.concatenate([part.obs[i, -1:, :2], sample])), color="tab:orange", lw=0.7, alpha=0.5)
    ax.plot(*project(part.obs[i, :, :2]), "o-", color="black", ms=2.5, lw=1.2, label="observed")
    ax.plot(*project(np.concatenate([part.obs[i, -1:, :2], part.fut[i, :, :2]])), "o-", color="tab:green", ms=2.5,
            lw=1.2, label="truth")
    ax.plot(*project(np.concatenate([part.obs[i, -1:, :2], fc.mean[i]])), "--", color="tab:blue", lw=1.4,
            label="forecast")
    cols, rows = project(np.concatenate([part.obs[i, :, :2], part.fut[i, :, :2], fc.mean[i],
                                         fc.samples[i].reshape(-1, 2)]))
    ax.set_xlim(max(cols.min() - CROP_MARGIN, 0), min(cols.max() + CROP_MARGIN, frame.image.shape[1]))
    ax.set_ylim(min(rows.max() + CROP_MARGIN, frame.image.shape[0]), max(rows.min() - CROP_MARGIN, 0))
    ax.set_title(title, fontsize=7)
    ax.set_xticks([])
    ax.set_yticks([])


def _cell_grid(coords: np.ndarray, values: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell edges along x and y (m) and ``values`` per cell (S,) as a (y, x) grid, NaN where no state is."""
    i, j = np.unique(coords[:, 0]), np.unique(coords[:, 1])
    grid = np.full((len(j), len(i)), np.nan)
    grid[np.searchsorted(j, coords[:, 1]), np.searchsorted(i, coords[:, 0])] = values
    return np.append(i - 0.5, i[-1] + 0.5) * cell, np.append(j - 0.5, j[-1] + 0.5) * cell, grid


def _reward_panel(fig, ax, model: TrainedModel, part: Windows, fc: Forecast, scene_maps: SceneMaps,
                  device: torch.device) -> None:
    """The state reward of window 0 of ``part`` per lattice cell, and its paths, in the agent frame (m)."""
    one = part.take(np.array([0]))
    lattice = model.lattice
    geometry = window_geometry(one, model.variant.lattice)
    features, _ = compute_features(one, lattice, geometry, model.variant.features, scene_maps=scene_maps)
    with torch.no_grad():
        reward = model.net.rewards(torch.from_numpy(features).to(device))[0]
    cell = float(geometry.cell_size[0])
    points = ax.pcolormesh(*_cell_grid(lattice.coords, reward[0].cpu().numpy(), cell), cmap="viridis",
                           shading="flat")
    fig.colorbar(points, ax=ax, label="state reward R(s)")

    def agent(world_xy):
        return (geometry.to_cells(world_xy[None]) * cell)[0].T

    ax.plot(*agent(one.obs[0, :, :2]), "o-", color="black", ms=2.5, lw=1.2, label="observed")
    origin = one.obs[0, -1:, :2]
    ax.plot(*agent(np.concatenate([origin, one.fut[0, :, :2]])), "o-", color="tab:green", ms=2.5, lw=1.2,
            label="truth")
    ax.plot(*agent(np.concatenate([origin, fc.mean[0]])), "--", color="tab:red", lw=1.4, label="forecast")
    ax.set_aspect("equal")
    ax.set_xlabel("along the observed heading (m)")
    ax.set_ylabel("to its left (m)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"{one.window_id[0]}: reward over the {lattice.n_states}-cell lattice (cell {cell:.2f} m)", fontsize=8)


def _save(fig: plt.Figure, path: str | Path, dpi: int) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    plt.close(fig)


def draw_scene_figures(model: TrainedModel, data: SplitData, scene_maps: SceneMaps,
                       frames: Mapping[str, ReferenceFrame | None], *, seed: int, device: torch.device,
                       n_windows: int, out: Mapping[str, str | Path], title: str, dpi: int = 80,
                       baselines: Mapping[str, BaselineSpec] = study.BASELINES) -> np.ndarray:
    """Draw :data:`~medirl.report.config.SCENE_FIGURES` (``out``: figure name -> PNG path) for
    ``n_windows`` test windows of ``data``.

    ``model`` is a kept model (:func:`medirl.train.load_checkpoint`), ``data`` the cell's
    draw it was trained and scored on, ``title`` names the run, ``baselines`` the study's
    baseline entries (:attr:`medirl.study.Study.baselines`), whose sampled ones are drawn beside
    the model. Returns the test rows drawn.
    """
    missing = sorted(set(SCENE_FIGURES) - set(out))
    if missing:
        raise ValueError(f"draw_scene_figures: no output path for {missing}")
    rows = pick_windows(data.test, frames, n_windows)
    part = data.test.take(rows)
    score = score_run(model, part, device, scene_maps=scene_maps, seed=seed)
    fc = score.forecast
    baseline_samples = _sampled_baselines(baselines, data, part, model.variant.predict.sampler, seed)
    ncols = min(2, len(part))
    nrows = -(-len(part) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 4.4 * nrows), squeeze=False)
    for ax in axes.ravel()[len(part):]:
        ax.set_visible(False)
    for i, ax in enumerate(axes.ravel()[:len(part)]):
        scene = str(part.scene[i])
        _forecast_panel(ax, frames[scene], scene_maps[scene], part, i, fc, _title(part, i, score, baseline_samples))
    axes[0, 0].legend(fontsize=7, loc="lower right")
    figure_title(fig, f"Forecasts over the scene: {title}", fontsize=10)
    fig.tight_layout()
    _save(fig, out["scene_forecasts"], dpi)
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    _reward_panel(fig, ax, model, part, fc, scene_maps, device)
    figure_title(fig, f"Learned reward: {title}", fontsize=10)
    fig.tight_layout()
    _save(fig, out["scene_reward"], dpi)
    return rows
