"""The agent-centric lattice MDP: states, actions, each window's placement, the expert path
(``docs/DESIGN.md``, "Lattice").

Each window gets its own ground-plane lattice, fixed to the pedestrian:

* origin at the last observed position ``p_7``;
* +x along the observed heading = the last observed displacement ``d_7 = p_7 - p_6``
  (the most recent earlier displacement longer than ``STILL_DISPLACEMENT`` when the
  pedestrian stood still, +x of the world when there is none), +y to its left;
* cell size ``c = max(cell_scale * |d_7|, min_cell_size)`` metres, i.e. (at the default
  ``cell_scale = 1``) the observed speed times ``dt``: one forward move per 0.4 s sample
  is then exactly constant velocity;
* actions: stay plus the 8 king moves (:data:`ACTIONS`), deterministic, masked
  (``next_state = -1``) where the successor would leave the lattice; with
  ``forward_moves``/``side_moves`` > 1 every move ``(dx, dy)`` with
  ``-1 <= dx <= forward_moves``, ``|dy| <= side_moves`` (the king moves first, in the
  order of :data:`ACTIONS`): on a finer lattice (``cell_scale`` < 1) several step
  lengths per 0.4 s are then moves, so walking faster, slower and stopping are all
  expressible and the timing follows from the MDP (the state after ``t`` moves *is*
  the position at sample ``t``);
* horizon ``H = 12``: the state after ``t`` moves is the position at future sample
  ``t`` (time-indexed), so "stay" expresses slowing down or stopping and the side
  moves express turning;
* cells ``x in [-cells_back, cells_forward]``, ``y in [-cells_side, cells_side]``.

World coordinates of cell ``(i, j)``: ``origin + c * R @ (i, j)`` with
``R = [[cos h, -sin h], [sin h, cos h]]`` for heading angle ``h``.

One :class:`Lattice` (built once per run by :func:`build_lattice`) serves every window;
a window set's :class:`Geometry` (:func:`window_geometry`, computed once per set) places
it in the world for the features (:mod:`medirl.features`), the expert projection
(:func:`expert_states`) and the forecasts (:mod:`medirl.predict`).
"""

from __future__ import annotations

import functools

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from medirl.settings import HORIZON, LatticeConfig

if TYPE_CHECKING:
    from medirl.data.windows import Windows

__all__ = ["HORIZON", "ACTIONS", "lattice_actions", "STILL_DISPLACEMENT", "Lattice", "Geometry", "rotate", "build_lattice",
           "window_geometry", "expert_states", "mirror_path", "lattice_floor", "projection_errors"]

ACTIONS = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], dtype=np.int64)
"""Action index -> cell step (dx, dy): 0 = stay, 1 = forward, then counter-clockwise."""

STILL_DISPLACEMENT = 0.01
"""Metres per step below which a displacement gives no heading (standing still: 2.5 cm/s)."""


@dataclass(frozen=True)
class Lattice:
    """The lattice MDP shared by every window (only its placement in the world differs)."""

    config: LatticeConfig
    """The extent it was built from."""
    coords: np.ndarray
    """int64 (S, 2) cell coordinates (i forward, j left) of each state."""
    next_state: torch.Tensor
    """long (S, A) successor of each state under each of :data:`ACTIONS`; -1 = leaves the lattice."""
    start_index: int
    """State index of cell (0, 0), where every window starts."""
    steps_to_reach: np.ndarray
    """int64 (S,) steps a walk at the observed speed needs from the start, ``ceil(cell_scale ×
    max(|i|, |j|))`` clipped to [1, HORIZON] (the SAM time t_s; = the least number of king
    moves at ``cell_scale = 1``)."""
    actions: np.ndarray
    """int64 (A, 2) cell step (dx, dy) of each action; index 0 = stay."""

    @property
    def n_states(self) -> int:
        return len(self.coords)

    @functools.cached_property
    def sam_time_groups(self) -> tuple[np.ndarray, list[np.ndarray], np.ndarray, np.ndarray]:
        """The states grouped by their SAM time (:attr:`steps_to_reach`), once per lattice: the
        distinct times ``(G,)`` (float64, ascending), each group's state indices, and each group's
        bounding box in cells, lowest and highest corner ``(G, 2)`` (float64)."""
        times = np.unique(self.steps_to_reach)
        groups = [np.flatnonzero(self.steps_to_reach == t) for t in times]
        cell = self.coords.astype(np.float64)
        return (times.astype(np.float64), groups, np.array([cell[states].min(axis=0) for states in groups]),
                np.array([cell[states].max(axis=0) for states in groups]))

    @property
    def mirrored_states(self) -> np.ndarray:
        """int64 (S,) index of the state ``(i, -j)`` of each state ``(i, j)``: the left-right flip of
        the heading-aligned frame (the lattice is symmetric in j, so this is a permutation)."""
        return self.index_of(self.coords * np.array([1, -1]))

    @property
    def mirrored_actions(self) -> np.ndarray:
        """int64 (A,) index of the move ``(dx, -dy)`` of each move ``(dx, dy)`` (the flip of :attr:`mirrored_states`)."""
        key = {tuple(a): k for k, a in enumerate(self.actions.tolist())}
        return np.array([key[(dx, -dy)] for dx, dy in self.actions.tolist()], dtype=np.int64)

    def index_of(self, cells: np.ndarray) -> np.ndarray:
        """State index of integer cells ``(..., 2)``; -1 outside the lattice."""
        cfg = self.config
        i, j = cells[..., 0], cells[..., 1]
        inside = (i >= -cfg.cells_back) & (i <= cfg.cells_forward) & (j >= -cfg.cells_side) & (j <= cfg.cells_side)
        index = (i + cfg.cells_back) * (2 * cfg.cells_side + 1) + (j + cfg.cells_side)
        return np.where(inside, index, -1)


def lattice_actions(cfg: LatticeConfig) -> np.ndarray:
    """The moves ``(A, 2)``: :data:`ACTIONS`, then the longer moves of the box in (dx, dy) order."""
    longer = [(dx, dy) for dx in range(-1, cfg.forward_moves + 1) for dy in range(-cfg.side_moves, cfg.side_moves + 1)
              if max(abs(dx), abs(dy)) > 1]
    return np.concatenate([ACTIONS, np.array(longer, dtype=np.int64).reshape(-1, 2)])


def build_lattice(cfg: LatticeConfig) -> Lattice:
    """Enumerate the cells row-major in (i, j) and tabulate the masked move transitions."""
    ii, jj = np.meshgrid(np.arange(-cfg.cells_back, cfg.cells_forward + 1),
                         np.arange(-cfg.cells_side, cfg.cells_side + 1), indexing="ij")
    coords = np.stack([ii.ravel(), jj.ravel()], axis=1).astype(np.int64)
    actions = lattice_actions(cfg)
    partial = Lattice(config=cfg, coords=coords, next_state=torch.empty(0), start_index=-1,
                      steps_to_reach=np.empty(0, dtype=np.int64), actions=actions)
    successors = partial.index_of(coords[:, None, :] + actions[None, :, :])
    start = int(partial.index_of(np.zeros(2, dtype=np.int64)))
    # The small tolerance keeps exact multiples (cell_scale 0.5 x 2 cells = 1 step) from rounding up.
    steps = np.clip(np.ceil(cfg.cell_scale * np.abs(coords).max(axis=1) - 1e-9), 1, HORIZON).astype(np.int64)
    return Lattice(config=cfg, coords=coords, next_state=torch.from_numpy(successors), start_index=start,
                   steps_to_reach=steps, actions=actions)


def rotate(rotation: np.ndarray, xy: np.ndarray, inverse: bool = False) -> np.ndarray:
    """``R xy`` (``R^T xy`` with ``inverse``) of each window's points: rotations ``(N, 2, 2)``, points ``(N, K, 2)``.

    Written out per coordinate, ``out_i = r_i0 x + r_i1 y``: the two products and the one sum of the
    matrix product (the same numbers to the bit), without einsum's per-point overhead (ten times
    slower on a block's lattice states).
    """
    r = (rotation.swapaxes(1, 2) if inverse else rotation)[:, None]  # (N, 1, 2, 2) against the K points
    out = np.empty(np.broadcast_shapes(xy.shape, r.shape[:2] + (2,)), dtype=np.result_type(rotation, xy))
    for i in range(2):
        out[..., i] = r[..., i, 0] * xy[..., 0] + r[..., i, 1] * xy[..., 1]
    return out


@dataclass(frozen=True)
class Geometry:
    """Where each window's lattice lies in the world."""

    origin: np.ndarray
    """float64 (N, 2) last observed position (world metres)."""
    rotation: np.ndarray
    """float64 (N, 2, 2) agent frame -> world rotation; column 0 = heading, column 1 = its left normal."""
    cell_size: np.ndarray
    """float64 (N,) cell edge in metres."""

    def __len__(self) -> int:
        return len(self.origin)

    def take(self, rows: slice | np.ndarray) -> "Geometry":
        """The geometry of windows ``rows`` (as :meth:`medirl.data.windows.Windows.take` / ``chunks``)."""
        return Geometry(self.origin[rows], self.rotation[rows], self.cell_size[rows])

    def _check(self, xy: np.ndarray, name: str) -> int:
        n = len(self.origin)
        if xy.shape[0] != n or xy.shape[-1] != 2:
            raise ValueError(f"{name}: expected shape ({n}, ..., 2) for {n} windows, got {xy.shape}")
        return n

    def to_world(self, cell_xy: np.ndarray) -> np.ndarray:
        """Cell coordinates ``(N, ..., 2)`` (may be fractional) -> world metres ``(N, ..., 2)``."""
        n = self._check(cell_xy, "to_world")
        flat = cell_xy.reshape(n, -1, 2) * self.cell_size[:, None, None]
        world = rotate(self.rotation, flat) + self.origin[:, None, :]
        return world.reshape(cell_xy.shape)

    def to_cells(self, world_xy: np.ndarray) -> np.ndarray:
        """World metres ``(N, ..., 2)`` -> fractional cell coordinates ``(N, ..., 2)`` (inverse of :meth:`to_world`)."""
        n = self._check(world_xy, "to_cells")
        flat = world_xy.reshape(n, -1, 2) - self.origin[:, None, :]
        local = rotate(self.rotation, flat, inverse=True) / self.cell_size[:, None, None]
        return local.reshape(world_xy.shape)


def _headings(displacements: np.ndarray) -> np.ndarray:
    """Unit heading per window from ``(N, 7, 2)`` displacements: the latest one of at
    least :data:`STILL_DISPLACEMENT` metres, +x of the world if none is."""
    length = np.linalg.norm(displacements, axis=-1)
    moving = length >= STILL_DISPLACEMENT
    # Index of the last moving step (argmax over the reversed mask finds the first True).
    last = displacements.shape[1] - 1 - np.argmax(moving[:, ::-1], axis=1)
    rows = np.arange(len(displacements))
    chosen = displacements[rows, last]
    heading = chosen / np.maximum(length[rows, last], 1e-12)[:, None]
    heading[~moving.any(axis=1)] = (1.0, 0.0)
    return heading


def window_geometry(windows: "Windows", cfg: LatticeConfig) -> Geometry:
    """Origin, heading rotation and speed-scaled cell size of each window (module docstring)."""
    obs = windows.obs[:, :, :2]
    displacements = np.diff(obs, axis=1)
    heading = _headings(displacements)
    rotation = np.stack([heading, np.stack([-heading[:, 1], heading[:, 0]], axis=1)], axis=2)
    cell = np.maximum(cfg.cell_scale * np.linalg.norm(displacements[:, -1], axis=-1), cfg.min_cell_size)
    return Geometry(origin=obs[:, -1].copy(), rotation=rotation, cell_size=cell)


def expert_states(windows: "Windows", lattice: Lattice, geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Project the demonstrated future onto a feasible lattice path (greedy).

    Starting at the origin cell, each step ``t = 1..H`` takes the available action whose
    successor is nearest (Euclidean, in cell units of the agent frame) to the true
    position at future sample ``t``; ties go to the lower action index (stay first).

    Returns:
        ``states`` int64 (N, H+1) (``states[:, 0]`` = start) and ``actions`` int64 (N, H).
    """
    target = geometry.to_cells(windows.fut[:, :, :2])  # (N, H, 2)
    next_state = lattice.next_state.numpy()
    n = len(windows)
    state = np.full(n, lattice.start_index, dtype=np.int64)
    states, actions = [state], []
    for t in range(HORIZON):
        succ = next_state[state]  # (N, A)
        succ_xy = lattice.coords[np.maximum(succ, 0)].astype(np.float64)
        dist = np.linalg.norm(succ_xy - target[:, t, None, :], axis=-1)
        dist[succ < 0] = np.inf
        action = np.argmin(dist, axis=1)
        state = succ[np.arange(n), action]
        states.append(state)
        actions.append(action)
    return np.stack(states, axis=1), np.stack(actions, axis=1)


def mirror_path(states: np.ndarray, actions: np.ndarray, lattice: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """The left-right mirror image ``(i, j) -> (i, -j)`` of lattice paths (:func:`expert_states`' output):
    each state and each move replaced by its flip (:attr:`Lattice.mirrored_states`, ``mirrored_actions``)."""
    return lattice.mirrored_states[states], lattice.mirrored_actions[actions]


FLOOR_CHUNK = 256
"""Windows per pass of :func:`lattice_floor` (bounds its ``(windows, S, A)`` temporaries)."""


def lattice_floor(windows: "Windows", lattice: Lattice, geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """The least ADE and FDE (metres) that any feasible ``HORIZON``-move lattice path reaches per window.

    ADE: by dynamic programming (Viterbi) over the lattice,
    ``C_0 = 0`` at the start cell (inf elsewhere),
    ``C_t(s') = min_{(s, a) : next_state[s, a] = s'} C_{t-1}(s) + c · |coords(s') - x_t|``
    (``x_t`` the true position at future sample t in cells, ``c`` the cell edge), and the
    floor is ``min_s C_H(s) / H``. FDE: the nearest cell to ``x_H`` that ``H`` moves reach.
    Both are the error of a perfect reward on this lattice: what no learned reward can go
    below (the greedy projection of :func:`expert_states`, which training learns, is at or above them).
    """
    next_state = lattice.next_state.numpy()
    n_states, n_actions = next_state.shape
    # predecessor[s', a] = the s with next_state[s, a] = s' (moves are shifts: at most one), or S (none).
    predecessor = np.full((n_states, n_actions), n_states)
    source, action = np.nonzero(next_state >= 0)
    predecessor[next_state[source, action], action] = source
    coords = lattice.coords.astype(np.float64)
    ade, fde = np.empty(len(windows)), np.empty(len(windows))
    for lo in range(0, len(windows), FLOOR_CHUNK):
        rows = slice(lo, lo + FLOOR_CHUNK)
        target = geometry.take(rows).to_cells(windows.fut[rows, :, :2])  # (n, H, 2)
        distance = np.linalg.norm(coords[None, None] - target[:, :, None], axis=-1)  # (n, H, S) cells
        distance *= geometry.cell_size[rows, None, None]
        cost = np.full((len(target), n_states + 1), np.inf)  # column S: "no predecessor"
        cost[:, lattice.start_index] = 0.0
        for t in range(HORIZON):
            cost[:, :n_states] = cost[:, predecessor].min(axis=-1) + distance[:, t]
        ade[rows] = cost[:, :n_states].min(axis=1) / HORIZON
        fde[rows] = np.where(np.isfinite(cost[:, :n_states]), distance[:, -1], np.inf).min(axis=1)
    return ade, fde


def projection_errors(windows: "Windows", lattice: Lattice, geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """ADE and FDE (metres) per window of the demonstration's greedy projection
    (:func:`expert_states`, the path training learns) against the true future."""
    states, _ = expert_states(windows, lattice, geometry)
    error = np.linalg.norm(geometry.to_world(lattice.coords[states[:, 1:]].astype(np.float64)) - windows.fut[..., :2],
                           axis=-1)
    return error.mean(axis=1), error[:, -1]
