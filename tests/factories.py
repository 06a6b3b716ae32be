"""Synthetic ``medirl.data.Windows`` for unit tests (straight and turning walkers with neighbours), and run records."""

from __future__ import annotations

import numpy as np

from medirl.data.windows import Windows
from medirl.layout import RunKey
from medirl.record import RunRecord, training_digest
from medirl.variant import Variant, resolve_variant

DT = 0.4


def walker(speed: float = 1.2, heading: float = 0.0, turn: float = 0.0, start=(0.0, 0.0), n_steps: int = 20,
           accel: float = 0.0) -> np.ndarray:
    """Positions (n_steps, 2) of a walker: per-step turn ``turn`` rad, speed change ``accel`` m/s per step."""
    pos = [np.asarray(start, dtype=float)]
    h, v = heading, speed
    for _ in range(n_steps - 1):
        pos.append(pos[-1] + v * DT * np.array([np.cos(h), np.sin(h)]))
        h += turn
        v = max(v + accel, 0.0)
    return np.stack(pos)


def make_windows(tracks: list[np.ndarray], neighbours: list[list[np.ndarray]] | None = None,
                 heights: list[float] | None = None, scene: str = "synthetic") -> Windows:
    """Windows from full 20-sample tracks (first 8 observed); ``neighbours[i]`` = 20-sample tracks
    (only their first 8 samples are kept, as the data layer does); ``heights`` adds z."""
    n = len(tracks)
    neighbours = neighbours or [[] for _ in range(n)]
    m = max((len(nb) for nb in neighbours), default=0)
    has_z = heights is not None
    d = 3 if has_z else 2
    full = np.stack(tracks)
    if has_z:
        full = np.concatenate([full, np.broadcast_to(np.asarray(heights)[:, None, None], (n, 20, 1))], axis=-1)
    nb_arr = np.full((n, m, 8, d), np.nan)
    for i, nbs in enumerate(neighbours):
        for j, track in enumerate(nbs):
            nb_arr[i, j, :, :2] = track[:8]
            if has_z:
                nb_arr[i, j, :, 2] = 1.7
    return Windows(obs=full[:, :8].copy(), fut=full[:, 8:].copy(), neighbours=nb_arr,
                   window_id=np.array([f"{scene}:{i}:0" for i in range(n)]), scene=np.array([scene] * n),
                   dt=DT, has_z=has_z)


def random_walkers(n: int, seed: int, turn_scale: float = 0.05, with_neighbours: bool = True,
                   has_z: bool = False) -> Windows:
    """``n`` walkers with random speed/heading/turn rate, each with 0-3 random neighbours."""
    rng = np.random.default_rng(seed)
    tracks, nbs = [], []
    for _ in range(n):
        start = rng.uniform(-5, 5, size=2)
        tracks.append(walker(speed=rng.uniform(0.6, 1.6), heading=rng.uniform(-np.pi, np.pi),
                             turn=rng.normal(0, turn_scale), start=start))
        count = rng.integers(0, 4) if with_neighbours else 0
        nbs.append([walker(speed=rng.uniform(0.5, 1.5), heading=rng.uniform(-np.pi, np.pi),
                           start=start + rng.uniform(-3, 3, size=2)) for _ in range(count)])
    heights = list(rng.uniform(1.5, 1.9, size=n)) if has_z else None
    return make_windows(tracks, nbs, heights)


def run_key(seed: int = 0, method: str = "test") -> RunKey:
    """A run of a made-up cell (training takes one to name its record)."""
    return RunKey("synthetic", "split", "subset", method, seed)


def run_record(run: RunKey | None = None, train_seconds: float = 1.0, variant: Variant | None = None,
               **fields) -> RunRecord:
    """A run record as training writes it, without training (the report and the job-time tests read
    records only), of ``variant`` (default: the code's defaults); ``fields`` override any other field."""
    variant = variant or resolve_variant({}, {}, "base")
    values = dict(run=run or run_key(), variant=variant, channel_names=("coords_x", "coords_y"), n_states=100,
                  state_dict_sha256="0" * 64, training_sha256=training_digest(variant), epochs_run=2, best_epoch=1,
                  best_loss=1.5, monitored="val_loss", n_train=24, n_val=8, train_seconds=train_seconds,
                  epoch_seconds=(0.4, 0.5), torch_version="2", device="cpu", n_test=12, forecast_seconds=0.3)
    return RunRecord(**(values | fields))
