"""Per-state feature channels of the reward network (``docs/DESIGN.md``, "Lattice").

The states are those of the agent-centric lattice (:mod:`medirl.lattice`: cell
coordinates ``(i, j)``, cell edge ``c``, heading frame), placed per window by its
:class:`~medirl.lattice.Geometry`. All channels are computed from the observed past
only; ``fut`` is never read here.

``coords``  ``coords_x = i / cells_forward``, ``coords_y = j / cells_side`` (agent frame,
            cell units) and, when ``"z" in state_dims``, ``coords_z`` = the pedestrian's
            last observed height in metres (the "state dimension" of the z ablation).
``sam``     Social Affinity Map: every neighbour is extrapolated with its own constant
            velocity to the time the pedestrian would reach the state (``t_s`` = the
            steps a walk at the observed speed needs, ``Lattice.steps_to_reach``) and counted in a
            polar histogram around the state — ``sam_sectors`` sectors (sector 0 centred
            on the pedestrian's heading, counter-clockwise) × rings between the
            ``sam_ring_edges`` (metres; first ring from 0). Channels ``sam_r{ring}_s{sector}``.
``motion``  ``motion_speed`` observed speed (m/s); ``motion_speed_change`` (m/s²,
            mean speed of the last two steps minus the first two, over the time between);
            ``motion_turn`` signed turn rate (rad/step, between the mean displacement
            of steps 1–3 and of steps 5–7); ``motion_align`` per state, cosine between
            the state's direction from the origin and the heading (0 at the origin);
            ``motion_turn_dist`` per state, distance in cells from the state to the
            constant-speed constant-turn-rate extrapolation at step ``t_s`` (one observed
            step per sample = ``1 / cell_scale`` cells).
``history`` speed history (opt-in; ``d_k`` the k-th observed displacement, k = 1..7):
            ``history_ratio_k`` = ``|d_k| / |d_7|`` for k = 1..6 and ``history_min_ratio``,
            ``history_max_ratio`` over k = 1..7 (``|d_7|`` floored at ``STILL_DISPLACEMENT``,
            ratios clipped to ``RATIO_CAP``: the speed trend relative to the step the lattice
            is scaled by); ``history_stopped`` fraction of steps shorter than ``STOPPED_STEP``;
            ``history_heading_change`` mean absolute turn (rad) between steps 4→5, 5→6, 6→7;
            ``history_gap_ahead`` distance (m, capped at ``GAP_CAP``) to the nearest neighbour
            within ``AHEAD_CONE`` of the heading and ``history_closing`` its closing speed (m/s,
            clipped to ``CLOSING_CAP``); per state ``history_mean_step_x`` = ``i · c / mean_k |d_k|
            / cells_forward``, the state's forward coordinate in units of the mean observed
            step (ratio capped at ``RATIO_CAP``), so the reward can tell "fewer forward cells
            than constant velocity" from the recent speed trend. Measured (zara1/zara2/hotel,
            dense [256, 128], 2000 windows × 3 epochs): lower validation NLL, deterministic ADE
            unchanged within ±0.005, hence not in the default ``channels``.
``scene``   walkable area at the state (:mod:`medirl.scene`): ``scene_walkable``,
            ``scene_distance`` (signed metres to the walkable boundary), ``scene_known``
            (0 where the window's scene has no map: "unknown"). Needs the dataset's scene
            maps (``compute_features(..., scene_maps=...)``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import numpy as np

from medirl.channels import channel_names
from medirl.lattice import HORIZON, STILL_DISPLACEMENT, Geometry, Lattice, rotate
from medirl.scene import SCENE_CHANNELS, scene_channels
from medirl.settings import FeatureConfig

if TYPE_CHECKING:
    from medirl.data.windows import Windows
    from medirl.scene import SceneMap

__all__ = ["channel_names", "compute_features", "mirror_features"]

RATIO_CAP = 4.0
"""Upper clip of the ``history`` step-length ratios (a near-still last step would make them explode)."""
STOPPED_STEP = 0.08
"""Metres per step below which a step counts as nearly stopped (0.2 m/s at dt = 0.4 s)."""
AHEAD_CONE = np.pi / 3
"""Half-angle (rad) around the heading within which a neighbour counts as ahead."""
GAP_CAP = 4.0
"""Metres to which the gap to the neighbour ahead is capped (also its value when nobody is ahead)."""

CLOSING_CAP = 3.0
"""m/s to which the closing speed on the neighbour ahead is clipped (two people walking head-on)."""



def _turn_rate(displacements: np.ndarray) -> np.ndarray:
    """Signed turn rate (rad/step) between the mean displacement of steps 1–3 and of 5–7;
    0 where either mean is shorter than :data:`STILL_DISPLACEMENT` (no reliable direction)."""
    early = displacements[:, 0:3].mean(axis=1)
    late = displacements[:, 4:7].mean(axis=1)
    angle = np.arctan2(early[:, 0] * late[:, 1] - early[:, 1] * late[:, 0], (early * late).sum(axis=1))
    valid = (np.linalg.norm(early, axis=1) >= STILL_DISPLACEMENT) & (np.linalg.norm(late, axis=1) >= STILL_DISPLACEMENT)
    # The two means are 4 steps apart (centres at steps 2 and 6).
    return np.where(valid, angle / 4.0, 0.0)


def _ring(distance: np.ndarray, rx: np.ndarray, ry: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Ring of each offset ``(rx, ry)``: the number of ``edges`` below ``hypot(rx, ry)`` (``d <= edge_k`` ->
    ring ``k``), given ``distance = sqrt(rx^2 + ry^2)``.

    ``distance`` (the square root of a rounded sum of rounded squares) is within 3 float64
    epsilons (relative) of ``hypot``, which is ten times slower, so only the offsets within
    8 epsilons of an edge are decided on ``hypot`` itself: the same rings as ``hypot`` alone.
    """
    ring = np.zeros(len(distance), dtype=np.int64)
    close = np.zeros(len(distance), dtype=bool)
    for edge in edges:
        ring += distance > edge
        close |= np.abs(distance - edge) <= 8 * np.finfo(np.float64).eps * edge
    ring[close] = np.searchsorted(edges, np.hypot(rx[close], ry[close]), side="left")
    return ring


def _sam(windows: "Windows", lattice: Lattice, geometry: Geometry, cfg: FeatureConfig) -> np.ndarray:
    """Social Affinity Map counts ``(N, S, rings * sectors)`` (module docstring).

    Works on the (window, neighbour) pairs that are present at the last observed time,
    not on the NaN-padded neighbour axis (in univ most of that axis is padding), and
    takes the angle only of the (pair, state) entries within the outer ring (most are
    beyond it). Rotation is linear, so each pair is put in the agent frame once:
    position ``R^T (p - o)`` and velocity ``R^T v``; at state ``s`` the neighbour is at
    ``q_t = R^T (p - o) + t R^T v``, ``t = t_s``. The states are taken in groups of one SAM
    time ``t``, which share that point: a pair whose ``q_t`` is farther than the outer ring
    from the bounding box of the group's states counts in no bin of the group, so only the
    entries of the other (pair, group) combinations are computed (in univ 14 % of the
    (pair, state) entries).
    """
    n, s = len(windows), lattice.n_states
    edges = np.asarray(cfg.sam_ring_edges, dtype=np.float64)
    n_rings, n_sectors = len(edges), cfg.sam_sectors
    n_bins = n_rings * n_sectors
    nb = windows.neighbours[..., :2]  # (N, M, 8, 2)
    if nb.shape[1] == 0:
        return np.zeros((n, s, n_bins))
    last, prev = nb[:, :, -1], nb[:, :, -2]
    win, col = np.nonzero(~np.isnan(last).any(axis=-1))
    p_last, p_prev = last[win, col], prev[win, col]
    # A neighbour seen only at the last time gets zero velocity rather than being dropped.
    velocity = np.where(np.isnan(p_prev), 0.0, p_last - p_prev)
    rotation = geometry.rotation[win]
    pos = rotate(rotation, (p_last - geometry.origin[win])[:, None], inverse=True)[:, 0]  # agent frame, metres
    vel = rotate(rotation, velocity[:, None], inverse=True)[:, 0]
    size = geometry.cell_size[win]
    cell = lattice.coords.astype(np.float64)
    times, groups, box_low, box_high = lattice.sam_time_groups  # the states of each SAM time, their boxes
    # Per coordinate, as contiguous (pairs, times) arrays: q_t and its distance outside each group's box.
    at = [pos[:, d, None] + times[None, :] * vel[:, d, None] for d in range(2)]
    gap = [np.maximum(0.0, np.maximum(box_low[:, d] * size[:, None] - at[d], at[d] - box_high[:, d] * size[:, None]))
           for d in range(2)]
    # The margin keeps the group test conservative against the rounding of the exact test below.
    reachable = gap[0] * gap[0] + gap[1] * gap[1] <= (edges[-1] * (1 + 1e-6) + 1e-9) ** 2  # (pairs, times)
    # The squared-distance prefilter is slightly wider than the outer ring, so that the
    # ring itself is decided on the exact distance (d <= edge_k -> ring k) below.
    reach2 = (edges[-1] * (1 + 1e-9)) ** 2
    hits = [np.empty(0, dtype=np.int64)]  # flat (window, state, bin) index of every count
    for k, states in enumerate(groups):
        near = np.flatnonzero(reachable[:, k])
        pairs_per_chunk = max(1, (1 << 21) // len(states))  # bounds the (pairs x states) temporaries
        for lo in range(0, len(near), pairs_per_chunk):
            pair = near[lo:lo + pairs_per_chunk]
            rel_x = at[0][pair, k, None] - cell[None, states, 0] * size[pair, None]
            rel_y = at[1][pair, k, None] - cell[None, states, 1] * size[pair, None]
            squared = rel_x * rel_x + rel_y * rel_y
            entry = np.flatnonzero(squared <= reach2)  # row-major (pair, state)
            rx, ry = rel_x.ravel()[entry], rel_y.ravel()[entry]
            ring = _ring(np.sqrt(squared.ravel()[entry]), rx, ry, edges)
            angle = np.arctan2(ry, rx)
            sector = np.floor((angle + np.pi / n_sectors) / (2 * np.pi / n_sectors)).astype(np.int64) % n_sectors
            pair_of, state_of = np.divmod(entry, len(states))
            flat = (win[pair][pair_of] * s + states[state_of]) * n_bins + ring * n_sectors + sector
            hits.append(flat[ring < n_rings])
    counts = np.bincount(np.concatenate(hits), minlength=n * s * n_bins)
    return counts.reshape(n, s, n_bins).astype(np.float64)


def _motion(windows: "Windows", lattice: Lattice, geometry: Geometry) -> np.ndarray:
    """Motion cue channels ``(N, S, 5)`` (module docstring)."""
    n, s = len(windows), lattice.n_states
    displacements = np.diff(windows.obs[:, :, :2], axis=1)  # (N, 7, 2)
    step_len = np.linalg.norm(displacements, axis=-1)
    speed = step_len[:, -1] / windows.dt
    # Mean speed of steps 6-7 minus steps 1-2; their centres are 5 steps apart.
    speed_change = (step_len[:, -2:].mean(axis=1) - step_len[:, :2].mean(axis=1)) / windows.dt / (5 * windows.dt)
    turn = _turn_rate(displacements)
    coords = lattice.coords.astype(np.float64)
    radius = np.linalg.norm(coords, axis=1)
    align = np.divide(coords[:, 0], radius, out=np.zeros(s), where=radius > 0)
    # Constant speed (one observed step per sample) and constant turn rate: point k = sum_{j=1..k} (cos jw, sin jw).
    k = np.arange(1, HORIZON + 1)
    steps = np.stack([np.cos(k[None, :] * turn[:, None]), np.sin(k[None, :] * turn[:, None])], axis=-1)
    path = np.cumsum(steps, axis=1) / lattice.config.cell_scale  # (N, H, 2) cells, path[:, k-1] = after k steps
    target = path[:, lattice.steps_to_reach - 1]  # (N, S, 2)
    # Written out: the same sum of squares as np.linalg.norm over the last axis, six times faster.
    offset_x, offset_y = coords[None, :, 0] - target[..., 0], coords[None, :, 1] - target[..., 1]
    turn_dist = np.sqrt(offset_x * offset_x + offset_y * offset_y)
    per_window = np.stack([speed, speed_change, turn], axis=1)[:, None, :].repeat(s, axis=1)
    return np.concatenate([per_window, np.broadcast_to(align, (n, s))[..., None], turn_dist[..., None]], axis=-1)


def _gap_ahead(windows: "Windows", geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m, capped at :data:`GAP_CAP`) to the nearest neighbour within
    :data:`AHEAD_CONE` of the heading at the last observed time, and its closing speed
    (m/s, > 0 = the gap shrinks; from the gap one step earlier, a neighbour unseen then
    counted as standing); ``GAP_CAP`` and 0 when nobody is ahead."""
    n = len(windows)
    nb = windows.neighbours[..., :2]
    if nb.shape[1] == 0:
        return np.full(n, GAP_CAP), np.zeros(n)
    last = nb[:, :, -1]
    prev = np.where(np.isnan(nb[:, :, -2]), last, nb[:, :, -2])
    rel = rotate(geometry.rotation, last - geometry.origin[:, None, :], inverse=True)  # agent frame
    gap = np.hypot(rel[..., 0], rel[..., 1])
    ahead = np.abs(np.arctan2(rel[..., 1], rel[..., 0])) <= AHEAD_CONE
    gap = np.where(ahead & ~np.isnan(gap), gap, np.inf)  # NaN (absent) compares False -> excluded
    nearest = np.argmin(gap, axis=1)
    rows = np.arange(n)
    dist = gap[rows, nearest]
    gap_before = np.linalg.norm(prev[rows, nearest] - windows.obs[:, -2, :2], axis=-1)
    found = np.isfinite(dist)
    closing = np.where(found, (gap_before - np.where(found, dist, 0.0)) / windows.dt, 0.0)
    # Clipped: a neighbour track switching identity between the two samples fakes huge speeds.
    return np.minimum(dist, GAP_CAP), np.clip(closing, -CLOSING_CAP, CLOSING_CAP)


def _history(windows: "Windows", lattice: Lattice, geometry: Geometry) -> np.ndarray:
    """Speed-history channels ``(N, S, 13)`` (module docstring, ``history``)."""
    n, s = len(windows), lattice.n_states
    displacements = np.diff(windows.obs[:, :, :2], axis=1)  # (N, 7, 2)
    step_len = np.linalg.norm(displacements, axis=-1)
    ref = np.maximum(step_len[:, -1], STILL_DISPLACEMENT)[:, None]
    ratios = np.minimum(step_len / ref, RATIO_CAP)  # (N, 7), ratios[:, 6] = 1 unless |d_7| is tiny
    stopped = (step_len < STOPPED_STEP).mean(axis=1)
    # Absolute heading change between consecutive steps 4->5, 5->6, 6->7 (0 where either is still).
    a, b = displacements[:, 3:6], displacements[:, 4:7]
    angle = np.abs(np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], (a * b).sum(axis=-1)))
    valid = (step_len[:, 3:6] >= STILL_DISPLACEMENT) & (step_len[:, 4:7] >= STILL_DISPLACEMENT)
    heading_change = np.where(valid, angle, 0.0).mean(axis=1)
    gap, closing = _gap_ahead(windows, geometry)
    per_window = np.concatenate([ratios[:, :6], ratios.min(axis=1, keepdims=True), ratios.max(axis=1, keepdims=True),
                                 np.stack([stopped, heading_change, gap, closing], axis=1)], axis=1)
    # Forward cell coordinate i in units of the mean observed step: i * c / mean|d_k| (c the cell edge).
    # The cell-to-mean-step ratio is capped like the step ratios (a standing pedestrian's 0.1 m cell
    # over a 1 cm mean step would otherwise dominate the channel's normalisation).
    scale = np.minimum(geometry.cell_size / np.maximum(step_len.mean(axis=1), STILL_DISPLACEMENT), RATIO_CAP)
    mean_step_x = lattice.coords[None, :, 0] * scale[:, None] / lattice.config.cells_forward
    return np.concatenate([np.broadcast_to(per_window[:, None, :], (n, s, per_window.shape[1])),
                           mean_step_x[..., None]], axis=-1)


def compute_features(windows: "Windows", lattice: Lattice, geometry: Geometry, cfg: FeatureConfig,
                     chunk_size: int = 512, scene_maps: "Mapping[str, SceneMap | None] | None" = None,
                     ) -> tuple[np.ndarray, list[str]]:
    """Per-state features ``float32 (N, S, C)`` and their channel names (module docstring).

    ``geometry`` is the windows' placement (:func:`medirl.lattice.window_geometry`),
    computed once by the caller and shared with the expert projection and the forecast.
    Reads ``windows.obs`` and ``windows.neighbours`` only — never ``windows.fut`` —
    so no future information can leak into the reward. Computed in chunks of
    ``chunk_size`` windows to bound the ``(windows × neighbours × states)`` temporaries.

    ``scene_maps`` (scene -> map or None; :func:`medirl.scene.load_scene_maps`) feeds the
    ``scene`` channels; None (a dataset without a ``scene_context``) makes every window's
    scene "unknown" (all three channels 0), which the job scripts report in their logs.

    Raises:
        ValueError: when ``coords`` with ``z`` is requested on windows without height.
    """
    wants_z = "coords" in cfg.channels and "z" in cfg.state_dims
    if wants_z and not windows.has_z:
        raise ValueError("features.state_dims contains 'z' but these windows have no height (has_z is false); "
                         "use state_dims [x, y] for this dataset")
    if len(geometry) != len(windows):
        raise ValueError(f"compute_features: geometry of {len(geometry)} windows for {len(windows)} windows")
    names = channel_names(cfg)
    out = np.empty((len(windows), lattice.n_states, len(names)), dtype=np.float32)
    coords = lattice.coords / np.array([lattice.config.cells_forward, max(lattice.config.cells_side, 1)])
    for rows, part in windows.chunks(chunk_size):
        geo = geometry.take(rows)
        blocks = []
        for group in cfg.channels:
            if group == "coords":
                blocks.append(coords[None])
                if wants_z:
                    blocks.append(part.obs[:, -1, 2, None, None])  # the height, the same in every state
            elif group == "sam":
                blocks.append(_sam(part, lattice, geo, cfg))
            elif group == "motion":
                blocks.append(_motion(part, lattice, geo))
            elif group == "scene":
                world = geo.to_world(np.broadcast_to(lattice.coords.astype(np.float64), (len(part), lattice.n_states, 2)))
                blocks.append(scene_channels(world, part.scene, scene_maps) if scene_maps is not None
                              else np.zeros((1, 1, len(SCENE_CHANNELS))))
            else:
                blocks.append(_history(part, lattice, geo))
        column = 0
        for block in blocks:  # each written (broadcast) into its columns, not concatenated first
            out[rows, :, column:column + block.shape[-1]] = block
            column += block.shape[-1]
    if not np.isfinite(out).all():
        raise ValueError("compute_features: non-finite feature values (NaN in the observed positions?)")
    return out, names


MIRROR_ODD = ("coords_y", "motion_turn")
"""Channels that change sign under the left-right flip of the agent frame (every other one keeps its value)."""


def mirror_features(features: np.ndarray, lattice: Lattice, cfg: FeatureConfig) -> np.ndarray:
    """Features ``(N, S, C)`` of the left-right mirror image of each window in its agent frame.

    The flip ``y -> -y`` of the heading-aligned frame moves state ``(i, j)`` to ``(i, -j)``
    (:attr:`~medirl.lattice.Lattice.mirrored_states`), negates the odd channels
    (:data:`MIRROR_ODD`: the lateral coordinate, the signed turn rate), maps SAM sector ``k``
    (centred at angle ``2 pi k / sam_sectors``) to sector ``-k mod sam_sectors``, and keeps the
    others, which are even in y (speeds, distances, ``|turn|``, cosines with the heading, the
    gap within the symmetric cone ahead). The ``scene`` channels keep their values at the
    flipped state: the features of the mirrored window *in the mirrored scene*, whereas
    mirroring the world coordinates would read the unmirrored map.
    """
    names = channel_names(cfg)
    source = {name: k for k, name in enumerate(names)}
    n_sectors = cfg.sam_sectors

    def partner(name: str) -> int:
        if name.startswith("sam_r"):
            ring, sector = name[len("sam_r"):].split("_s")
            return source[f"sam_r{ring}_s{(-int(sector)) % n_sectors}"]
        return source[name]

    order = np.array([partner(name) for name in names])
    sign = np.array([-1.0 if name in MIRROR_ODD else 1.0 for name in names], dtype=features.dtype)
    return features[:, lattice.mirrored_states][:, :, order] * sign
