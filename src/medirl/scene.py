"""Scene context: walkable-area masks projected into each window's lattice.

A scene map is a binary walkable mask in a video frame's pixels (value 1 =
walkable) and a 3 × 3 homography ``H`` from pixels to world metres.  A world
point ``(x, y)`` of the trajectory files lands on the mask at
``p = H^-1 @ [x, y, 1]``, ``p = p[:2] / p[2]``, read as ``(row, col)`` or as
``(col, row)`` of the mask depending on the source (``SceneMapConfig.pixel_order`` in
:mod:`medirl.data.config`; the maps are part of a dataset's config entry,
``scene_context``, fetched and checksum-verified like its trajectories;
``/work/shared/data/README.md``, "eth_ucy_scenes": eth and hotel give
``(row, col)``, zara1, zara2 and univ give ``(col, row)``).

Channels per lattice state (:func:`scene_channels`), in the agent frame:

``scene_walkable``   1 where the state's world position is on a walkable pixel, else 0;
``scene_distance``   signed distance (m) from the state to the nearest walkable/not-walkable
                     boundary, positive on walkable ground, clipped to ±``DISTANCE_CAP``;
``scene_known``      1 where the window's scene has a map and the state lies inside its
                     image; elsewhere 0, and the other two channels are 0 ("unknown": the
                     reward cannot tell an unmapped scene from mapped open ground).

The distance is the Euclidean distance transform of the mask (in pixels, to the nearest
pixel of the other class) times the local metres per pixel, ``sqrt |det J|`` of the
pixel -> world map at the pixel — exact for the scale-and-offset maps, and for the
projective ETH/HOTEL homographies accurate while the scale changes little over a few
metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional

import numpy as np

from medirl.data.config import DatasetConfig, SceneMapConfig

__all__ = ["SceneMaps", "DISTANCE_CAP", "SCENE_CHANNELS", "SceneMap", "load_scene_map", "load_scene_maps",
           "scene_channels", "walkable_fraction"]
DISTANCE_CAP = 3.0
"""Metres to which the signed boundary distance is clipped (farther walls do not steer a 4.8 s walk)."""
SCENE_CHANNELS = ("scene_walkable", "scene_distance", "scene_known")


@dataclass(frozen=True)
class SceneMap:
    """A loaded scene map: mask, signed distance and the world -> pixel map."""

    walkable: np.ndarray
    """bool (rows, cols) walkable pixels."""
    signed_pixels: np.ndarray
    """float32 (rows, cols) signed distance to the other class in pixels (> 0 walkable)."""
    world_to_pixel: np.ndarray
    """float64 (3, 3) = H^-1."""
    pixel_to_world: np.ndarray
    """float64 (3, 3) = H."""
    pixel_order: str
    """``row_col`` or ``col_row`` (module docstring)."""

    def pixels(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points ``(..., 2)`` -> fractional (row, col) of the mask."""
        homogeneous = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ self.world_to_pixel.T
        p = homogeneous[..., :2] / homogeneous[..., 2:3]
        return (p[..., 0], p[..., 1]) if self.pixel_order == "row_col" else (p[..., 1], p[..., 0])

    def metres_per_pixel(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """``sqrt |det J|`` of the pixel -> world map at (row, col) (module docstring)."""
        u, v = (row, col) if self.pixel_order == "row_col" else (col, row)
        h = self.pixel_to_world
        w = h[2, 0] * u + h[2, 1] * v + h[2, 2]
        x = (h[0, 0] * u + h[0, 1] * v + h[0, 2]) / w
        y = (h[1, 0] * u + h[1, 1] * v + h[1, 2]) / w
        # d(x, y)/d(u, v) of a projective map: (H[:2, :2] - (x, y)^T H[2, :2]) / w.
        j00, j01 = (h[0, 0] - x * h[2, 0]) / w, (h[0, 1] - x * h[2, 1]) / w
        j10, j11 = (h[1, 0] - y * h[2, 0]) / w, (h[1, 1] - y * h[2, 1]) / w
        return np.sqrt(np.abs(j00 * j11 - j01 * j10))

    def lookup(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(walkable, signed distance in m, known)`` at world points ``(..., 2)`` (nearest pixel)."""
        row, col = self.pixels(xy)
        r, c = np.rint(row), np.rint(col)
        rows, cols = self.walkable.shape
        known = (r >= 0) & (r < rows) & (c >= 0) & (c < cols) & np.isfinite(r) & np.isfinite(c)
        ri = np.where(known, r, 0).astype(np.int64)
        ci = np.where(known, c, 0).astype(np.int64)
        walkable = np.where(known, self.walkable[ri, ci], False)
        distance = self.signed_pixels[ri, ci] * self.metres_per_pixel(ri.astype(float), ci.astype(float))
        distance = np.where(known, np.clip(distance, -DISTANCE_CAP, DISTANCE_CAP), 0.0)
        return walkable, distance, known


def _read_mask(path: Path) -> np.ndarray:
    from PIL import Image  # pillow comes with matplotlib

    try:
        with Image.open(path) as image:
            grey = np.asarray(image.convert("L"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the scene mask as an image ({exc})") from exc
    return grey > 0


def _read_homography(path: Path) -> np.ndarray:
    try:
        h = np.loadtxt(path, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read a 3 x 3 homography ({exc})") from exc
    if h.shape != (3, 3) or not np.isfinite(h).all() or abs(np.linalg.det(h)) < 1e-15:
        raise ValueError(f"{path}: expected an invertible finite 3 x 3 matrix, got shape {h.shape}")
    return h


def load_scene_map(cfg: SceneMapConfig, root: str | Path) -> SceneMap:
    """Read a scene's mask and homography (paths under ``root``) and precompute the distance map."""
    from scipy.ndimage import distance_transform_edt

    root = Path(root)
    walkable = _read_mask(root / cfg.mask)
    h = _read_homography(root / cfg.homography)
    if walkable.all() or not walkable.any():
        raise ValueError(f"{root / cfg.mask}: the mask has no boundary (all pixels {'' if walkable.any() else 'not '}walkable)")
    # distance_transform_edt gives each non-zero pixel its distance to the nearest zero pixel.
    inside = distance_transform_edt(walkable)
    outside = distance_transform_edt(~walkable)
    signed = np.where(walkable, inside - 0.5, -(outside - 0.5)).astype(np.float32)
    return SceneMap(walkable=walkable, signed_pixels=signed, world_to_pixel=np.linalg.inv(h), pixel_to_world=h,
                    pixel_order=cfg.pixel_order)


def walkable_fraction(scene_map: SceneMap, xy: np.ndarray) -> float:
    """Share of world points ``(N, 2)`` that land on walkable pixels (points off the image count as not)."""
    walkable, _, _ = scene_map.lookup(np.asarray(xy, dtype=np.float64))
    return float(walkable.mean())


def scene_channels(world_xy: np.ndarray, scenes: np.ndarray, maps: Mapping[str, SceneMap | None]) -> np.ndarray:
    """The three scene channels ``(N, S, 3)`` at each window's state positions.

    Args:
        world_xy: ``(N, S, 2)`` world positions of every lattice state of every window.
        scenes: ``(N,)`` scene (file stem) of each window.
        maps: scene -> its map, or None for a scene without one (e.g. uni_examples);
            a scene missing from ``maps`` is an error, so a typo in the config cannot
            silently turn a mapped scene into "unknown".
    """
    n, s, _ = world_xy.shape
    out = np.zeros((n, s, len(SCENE_CHANNELS)))
    for scene in np.unique(scenes):
        if scene not in maps:
            raise ValueError(f"scene {scene!r} has no entry in the dataset's scene_of mapping "
                             f"(known: {sorted(maps)}); map it to a scene map or to null")
        scene_map = maps[scene]
        if scene_map is None:
            continue
        rows = np.flatnonzero(scenes == scene)
        walkable, distance, known = scene_map.lookup(world_xy[rows])
        out[rows] = np.stack([walkable, distance, known], axis=-1)
    return out


SceneMaps = Mapping[str, Optional[SceneMap]]
"""Scene (trajectory file stem) -> its map, or None for a scene without one."""


def load_scene_maps(dataset: DatasetConfig, data_dir: str | Path) -> SceneMaps | None:
    """Every scene of ``dataset`` -> its loaded map (None where it has none); None when the
    dataset has no ``scene_context``. Each map is read once however many scenes share it."""
    context = dataset.scene_context
    if context is None:
        return None
    root = Path(data_dir) / context.root
    loaded = {name: load_scene_map(cfg, root) for name, cfg in context.maps.items()
              if name in set(context.scene_of.values())}
    return {scene: (None if name is None else loaded[name]) for scene, name in context.scene_of.items()}
