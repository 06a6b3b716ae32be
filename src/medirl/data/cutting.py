"""Cutting ``Tracks`` into ``Windows`` (vectorised over all windows of a file).

``sliding`` follows the Social-GAN ``TrajectoryDataset`` rule exactly: per file
(and recording group), take the sorted list of unique frames; every start index
over that list (stride 1) takes 20 consecutive *list entries* (gaps in the frame
numbers do not break a sequence); a pedestrian counts when present in all 20 of
them; the sequence counts when more than ``min_peds`` pedestrians do
(``num_peds_considered > min_peds``, ``min_peds = 1``); every counted pedestrian
gives one window.

``tracklet`` gives one window per track of exactly 20 consecutive grid steps
(first 8 observed, last 12 future), as THÖR-MAGNI's challenge tracklets are cut.

In both, the neighbours of a window are every *other* agent of the same group
with at least one sample at the window's 8 observed frames (it need not be
present in all 20); absent samples are NaN. An agent is a track, or, where the
format names an ``agent`` column (THÖR-MAGNI helmets), the physical agent, so
consecutive tracklets of one helmet fill one neighbour slot. Neighbours are packed
to the front of the M axis in agent order.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .loaders import Tracks
from .windows import OBS_LEN, SEQ_LEN, Windows


def _dense(steps: np.ndarray, frame_idx: np.ndarray, key: np.ndarray, pos_rows: np.ndarray):
    """Frame-list x key arrays (positions NaN where absent, presence) for the rows of one group."""
    keys, key_idx = np.unique(key, return_inverse=True)
    pos = np.full((len(steps), len(keys), pos_rows.shape[1]), np.nan)
    pos[frame_idx, key_idx] = pos_rows
    present = np.zeros((len(steps), len(keys)), dtype=bool)
    present[frame_idx, key_idx] = True
    return keys, pos, present


def _neighbours(pos: np.ndarray, present: np.ndarray, start: np.ndarray, own: np.ndarray) -> np.ndarray:
    """Packed (W, M, 8, D) observed positions of every agent but ``own`` seen at one of the 8 observed frames."""
    t_obs = start[:, None] + np.arange(OBS_LEN)
    seen = present[t_obs].any(axis=1)  # (W, A)
    seen[np.arange(len(own)), own] = False
    m = int(seen.sum(axis=1).max()) if len(own) else 0
    order = np.argsort(~seen, axis=1, kind="stable")[:, :m]  # seen agents first, in agent order
    valid = np.take_along_axis(seen, order, axis=1)
    nb = pos[t_obs[:, None, :], order[:, :, None]]
    nb[~valid] = np.nan
    return nb


def cut_windows(tr: Tracks, windowing: str, min_peds: int = 1,
                log: Callable[[str], None] = print) -> tuple[Windows, np.ndarray]:
    """Windows of one file, and the track name of each window (the unit of random splits)."""
    d = tr.pos.shape[1]
    parts, track_of_window = [], []
    skipped = 0
    for g in np.unique(tr.group):
        rows = np.flatnonzero(tr.group == g)
        steps, frame_idx = np.unique(tr.step[rows], return_inverse=True)
        tracks, pos, present = _dense(steps, frame_idx, tr.track[rows], tr.pos[rows])
        n_frames = len(steps)
        if windowing == "sliding":
            if n_frames < SEQ_LEN:
                continue
            csum = np.concatenate([np.zeros((1, present.shape[1]), np.int64), np.cumsum(present, axis=0)])
            full = (csum[SEQ_LEN:] - csum[:-SEQ_LEN]) == SEQ_LEN  # (S, P): present in all 20 list entries
            counted = full.sum(axis=1) > min_peds
            start, ped = np.nonzero(full & counted[:, None])
        else:
            first = np.argmax(present, axis=0)
            span = np.minimum(first[:, None] + np.arange(SEQ_LEN), n_frames - 1)  # (P, 20) frame indices
            # Exactly 20 samples, all inside 20 list entries that are 20 consecutive grid steps.
            ok = ((present.sum(axis=0) == SEQ_LEN)
                  & present[span, np.arange(len(tracks))[:, None]].all(axis=1)
                  & (steps[span[:, -1]] - steps[first] == SEQ_LEN - 1))
            skipped += int((~ok).sum())
            ped = np.flatnonzero(ok)
            start = first[ped]
        seq = pos[start[:, None] + np.arange(SEQ_LEN), ped[:, None]]  # (W, 20, D)
        if np.array_equal(tr.agent[rows], tr.track[rows]):
            agents, apos, apresent = tracks, pos, present
        else:
            agents, apos, apresent = _dense(steps, frame_idx, tr.agent[rows], tr.pos[rows])
        agent_of_track = np.zeros(tr.track.max() + 1, dtype=np.int64)
        agent_of_track[tr.track[rows]] = tr.agent[rows]
        own = np.searchsorted(agents, agent_of_track[tracks[ped]])
        nb = _neighbours(apos, apresent, start, own)
        stamps = np.empty(n_frames, dtype=tr.stamp.dtype)
        stamps[frame_idx] = tr.stamp[rows]
        names = tr.track_names[tracks[ped]]
        wid = np.char.add(np.char.add(f"{tr.scene}:", stamps[start].astype(str)), np.char.add(":", names))
        parts.append(Windows(obs=seq[:, :OBS_LEN], fut=seq[:, OBS_LEN:], neighbours=nb, window_id=wid,
                             scene=np.full(len(ped), tr.scene), dt=tr.dt, has_z=d == 3))
        track_of_window.append(names)
    if skipped:
        log(f"{tr.path}: skipped {skipped} track(s) that do not have exactly {SEQ_LEN} consecutive samples")
    if not parts:
        empty = Windows(obs=np.zeros((0, OBS_LEN, d)), fut=np.zeros((0, SEQ_LEN - OBS_LEN, d)),
                        neighbours=np.zeros((0, 0, OBS_LEN, d)), window_id=np.zeros(0, str),
                        scene=np.zeros(0, str), dt=tr.dt, has_z=d == 3)
        return empty, np.zeros(0, str)
    return Windows.concat(parts), np.concatenate(track_of_window)
