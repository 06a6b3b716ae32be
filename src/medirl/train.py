"""Training the reward network with the MaxEnt (or mse) objective.

Objectives (``TrainConfig.loss``), per window, with ``log pi_t`` from
:func:`medirl.mdp.soft_value_iteration` on the network's reward and the
demonstration projected onto the lattice (:func:`medirl.lattice.expert_states`):

``maxent``
    expert-path negative log-likelihood ``L = -sum_{t=0..H-1} log pi_t(a_t | s_t)``,
    averaged over the windows of a batch. At ``gamma = 1`` the policy is the MaxEnt
    path distribution ``P(path) ∝ exp(sum_t R(s_t))`` and ``dL/dR = E[mu] - mu_D``
    (expected minus demonstrated state visitation; Wulfmeier et al. 2015, Eq. 8 with
    the sign of a loss), which autograd back-propagates into the network. At
    ``gamma < 1`` it is the exact likelihood of the demonstrated actions under the
    discounted soft policy.
``mse``
    mean squared error between the expected state visitation ``E[mu]``
    (:func:`medirl.mdp.state_visitation`, visits summed over t = 0..H) and the
    demonstrated visitation ``mu_D`` (visits of the projected path), averaged over
    states and windows — the "visitation" reading of the replication's MSE ablation.

Optimisation: Adam (learning rate, weight decay) over shuffled mini-batches, one
validation pass per epoch, early stopping after ``patience`` epochs without a lower
validation loss, best weights restored. Determinism: the initialisation is drawn
from ``torch.manual_seed(seed)`` inside a forked RNG (the caller's global state is
untouched) on the CPU, shuffling from its own ``torch.Generator``; on CPU the same
seed and thread count give bit-identical losses.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import pickle
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
import torch

from medirl.features import channel_names, compute_features, mirror_features
from medirl.fileio import atomic_write
from medirl.lattice import HORIZON, Geometry, Lattice, build_lattice, expert_states, mirror_path, window_geometry
from medirl.mdp import soft_value_iteration, state_visitation
from medirl.model import RewardNet, build_reward_net
from medirl.optim import FusedAdam
from medirl.settings import FeatureConfig, TrainConfig
from medirl.variant import Variant

if TYPE_CHECKING:
    from medirl.scene import SceneMaps
    from medirl.data.windows import Windows

__all__ = ["TrainResult", "train_variant", "save_checkpoint", "load_checkpoint", "restore_network",
           "prepare_inputs", "batch_loss", "read_metadata", "state_dict_digest", "lattice_digest"]

FEATURE_CHUNK = 2048
"""Windows per feature chunk (bounds the (windows × states × channels) temporaries)."""
EVAL_CHUNK = 1024
"""Windows per forward pass when computing the validation loss."""


@dataclass
class TrainResult:
    """What :func:`train_variant` returns."""

    state_dict: dict[str, torch.Tensor]
    """Best weights (and normalisation buffers), on the CPU."""
    metadata: dict
    """JSON-able: variant, channel_names, n_states, seed, epochs_run, best_epoch, train_seconds,
    epoch_seconds (wall seconds of each epoch: its training pass and validation loss), ..."""
    history: list[dict]
    """One row per epoch: ``epoch`` (1-based), ``train_loss``, ``val_loss``."""


def prepare_inputs(net: RewardNet, windows: "Windows", lattice: Lattice, geometry: Geometry,
                   cfg: FeatureConfig, scene_maps: "SceneMaps | None" = None, mirror: bool = False) -> torch.Tensor:
    """Raw (un-normalised) network inputs ``net.reduce(features)`` for all windows, on the CPU.

    Features are computed chunk by chunk so the full ``(N, S, C)`` map of a large
    split never has to be held at once when the dense network pools it. ``mirror``:
    followed by the inputs of the windows' mirror images (:func:`medirl.features.mirror_features`,
    flipped before the dense pooling), ``(2 N, ...)``.
    """
    parts, mirrored = [], []
    for rows, part in windows.chunks(FEATURE_CHUNK):
        features, _ = compute_features(part, lattice, geometry.take(rows), cfg, scene_maps=scene_maps)
        with torch.no_grad():
            parts.append(net.reduce(torch.from_numpy(features).to(net.feature_mean.device)).cpu())
            if mirror:
                flipped = np.ascontiguousarray(mirror_features(features, lattice, cfg))
                mirrored.append(net.reduce(torch.from_numpy(flipped).to(net.feature_mean.device)).cpu())
    return torch.cat(parts + mirrored)


def _channel_stats(reduced: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-channel mean and std (float64 accumulation) over every window and state/block."""
    flat = reduced.reshape(-1, reduced.shape[-1]).double()
    return flat.mean(dim=0).float(), flat.std(dim=0, correction=0).float()


def _demonstrations(net: RewardNet, windows: "Windows", lattice: Lattice, variant: Variant, device: torch.device,
                    scene_maps: "SceneMaps | None", fit_normalisation: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Normalised network inputs and the projected expert path (states, actions) of a window set, on ``device``.

    The set's geometry is computed once and serves both. ``fit_normalisation``: first set
    the network's channel statistics from these windows (the training set does), and with
    ``TrainConfig.mirror`` append their mirror images (statistics over both).
    """
    geometry = window_geometry(windows, variant.lattice)
    mirror = fit_normalisation and variant.train.mirror
    reduced = prepare_inputs(net, windows, lattice, geometry, variant.features, scene_maps, mirror=mirror)
    if fit_normalisation:
        net.set_normalisation(*(t.to(device) for t in _channel_stats(reduced)))
    states, actions = expert_states(windows, lattice, geometry)
    if mirror:
        flipped = mirror_path(states, actions, lattice)
        states, actions = np.concatenate([states, flipped[0]]), np.concatenate([actions, flipped[1]])
    return net.normalise(reduced.to(device)), torch.from_numpy(states).to(device), torch.from_numpy(actions).to(device)


def batch_loss(net: RewardNet, encoded: torch.Tensor, states: torch.Tensor, actions: torch.Tensor,
               next_state: torch.Tensor, start_index: int, cfg: TrainConfig) -> torch.Tensor:
    """Mean objective over a batch (module docstring); ``states`` (B, H+1), ``actions`` (B, H)."""
    reward = net.reward_from_encoded(encoded)
    log_policy = soft_value_iteration(reward, next_state, HORIZON, cfg.gamma,
                                      net.action_reward_from_encoded(encoded))  # (B, H, S, A)
    batch = torch.arange(len(states), device=states.device)[:, None]
    if cfg.loss == "maxent":
        steps = torch.arange(HORIZON, device=states.device)[None, :]
        return -log_policy[batch, steps, states[:, :HORIZON], actions].sum(dim=1).mean()
    start = torch.zeros(reward.shape[-1], device=reward.device, dtype=reward.dtype)
    start[start_index] = 1.0
    expected = state_visitation(log_policy, next_state, start)
    demonstrated = torch.zeros_like(expected).scatter_add_(1, states, torch.ones_like(states, dtype=expected.dtype))
    return ((expected - demonstrated) ** 2).mean()


def _evaluate(net: RewardNet, encoded: torch.Tensor, states: torch.Tensor, actions: torch.Tensor,
              next_state: torch.Tensor, start_index: int, cfg: TrainConfig) -> float:
    """Window-weighted mean loss over a whole set, without gradients."""
    total = 0.0
    with torch.no_grad():
        for lo in range(0, len(encoded), EVAL_CHUNK):
            sl = slice(lo, lo + EVAL_CHUNK)
            loss = batch_loss(net, encoded[sl], states[sl], actions[sl], next_state, start_index, cfg)
            total += float(loss) * len(encoded[sl])
    return total / len(encoded)


def _train_epoch(net: RewardNet, optimiser: FusedAdam, data: tuple[torch.Tensor, ...],
                 order: torch.Tensor, next_state: torch.Tensor, start_index: int, cfg: TrainConfig) -> float:
    """One pass over the shuffled training windows in mini-batches; returns the window-weighted mean loss."""
    encoded, states, actions = data
    net.train()
    total = 0.0
    for lo in range(0, len(order), cfg.batch_size):
        idx = order[lo:lo + cfg.batch_size]
        loss = batch_loss(net, encoded[idx], states[idx], actions[idx], next_state, start_index, cfg)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        total += float(loss.detach()) * len(idx)
    return total / len(order)


def train_variant(train: "Windows", val: "Windows", variant: Variant, seed: int, device: torch.device,
                  progress: Callable[[str], None] = print, scene_maps: "SceneMaps | None" = None) -> TrainResult:
    """Train ``variant``'s reward network on ``train``, early-stopping on ``val``.

    ``scene_maps`` (:func:`medirl.scene.load_scene_maps`) feeds the ``scene`` channels.

    Returns the best-validation weights (training loss decides when ``val`` is empty),
    the metadata for ``model.json`` and the per-epoch history.
    """
    if len(train) == 0:
        raise ValueError("train_variant: the training set is empty")
    if variant.requires_z and not train.has_z:
        raise ValueError("train_variant: the variant needs the height z (state_dims has z) but the data has none")
    cfg = variant.train
    started = time.perf_counter()
    lattice = build_lattice(variant.lattice)  # once per run: every window set shares it
    names = channel_names(variant.features)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = build_reward_net(variant.model, len(names), lattice.coords, len(lattice.actions),
                               lattice.cv_move_distance)
    net.to(device)
    train_data = _demonstrations(net, train, lattice, variant, device, scene_maps, fit_normalisation=True)
    has_val = len(val) > 0
    val_data = _demonstrations(net, val, lattice, variant, device, scene_maps) if has_val else None
    next_state = lattice.next_state.to(device)
    # The fused kernel is ~4x faster than the per-tensor loop on a 12 M-parameter net
    # (the paper-width layers) and is elementwise, hence just as deterministic;
    # FusedAdam runs it without torch.optim's 1.3 s compiler-stack import (medirl.optim).
    optimiser = FusedAdam(net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
    generator = torch.Generator().manual_seed(seed)
    history: list[dict] = []
    epoch_seconds: list[float] = []
    best = (math.inf, 0, copy.deepcopy(net.state_dict()))
    for epoch in range(1, cfg.epochs + 1):
        epoch_start = time.perf_counter()
        order = torch.randperm(len(train_data[0]), generator=generator).to(device)  # 2 N with mirror
        train_loss = _train_epoch(net, optimiser, train_data, order, next_state, lattice.start_index, cfg)
        net.eval()
        val_loss = (_evaluate(net, *val_data, next_state, lattice.start_index, cfg) if has_val else math.nan)
        history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss})
        monitored = val_loss if has_val else train_loss
        if not math.isfinite(monitored):
            raise FloatingPointError(f"train_variant: non-finite loss at epoch {epoch} ({monitored})")
        if monitored < best[0]:
            best = (monitored, epoch, copy.deepcopy(net.state_dict()))
        epoch_seconds.append(time.perf_counter() - epoch_start)
        progress(f"epoch {epoch}/{cfg.epochs} train_loss {train_loss:.4f} val_loss {val_loss:.4f} "
                 f"best_epoch {best[1]} ({epoch_seconds[-1]:.1f} s)")
        if epoch - best[1] >= cfg.patience:
            progress(f"early stop: no lower {'validation' if has_val else 'training'} loss for {cfg.patience} epochs")
            break
    state_dict = {k: v.detach().cpu().clone() for k, v in best[2].items()}
    metadata = {
        "variant": variant.to_dict(),
        "state_dict_sha256": state_dict_digest(state_dict),
        "lattice_sha256": lattice_digest(variant),
        "channel_names": names,
        "n_channels": len(names),
        "n_states": lattice.n_states,
        "seed": seed,
        "epochs_run": len(history),
        "best_epoch": best[1],
        "best_loss": best[0],
        "monitored": "val_loss" if has_val else "train_loss",
        "n_train": len(train),
        "n_val": len(val),
        "train_seconds": time.perf_counter() - started,
        "epoch_seconds": epoch_seconds,
        "torch_version": torch.__version__,
        "device": str(device),
    }
    return TrainResult(state_dict=state_dict, metadata=metadata, history=history)


def save_checkpoint(result: TrainResult, pt_path: str | Path | None, json_path: str | Path) -> None:
    """Write the state dict (``torch.save``; skipped when ``pt_path`` is None) and the metadata (JSON), each atomically."""
    if pt_path is not None:
        atomic_write(pt_path, lambda tmp: torch.save(result.state_dict, tmp))
    atomic_write(json_path, lambda tmp: tmp.write_text(json.dumps(result.metadata, indent=2, sort_keys=True)))


def restore_network(variant: Variant, metadata: dict, state_dict: dict[str, torch.Tensor], device: torch.device,
                    where: str = "metadata") -> RewardNet:
    """The trained network of ``variant`` with ``state_dict`` loaded, in eval mode on ``device``.

    ``metadata`` is a :class:`TrainResult`'s (``channel_names``, ``n_states``); ``where``
    names it in errors.
    """
    lattice = build_lattice(variant.lattice)
    if lattice.n_states != metadata["n_states"]:
        raise ValueError(f"{where}: n_states {metadata['n_states']} does not match the lattice "
                         f"of its variant ({lattice.n_states})")
    net = build_reward_net(variant.model, len(metadata["channel_names"]), lattice.coords, len(lattice.actions),
                           lattice.cv_move_distance)
    net.load_state_dict(state_dict)
    return net.to(device).eval()


def state_dict_digest(state_dict: dict[str, torch.Tensor]) -> str:
    """SHA-256 over a state dict's names, dtypes, shapes and bytes, in name order (``model.json``
    stores it, so a ``model.pt`` that is not the one trained with the record is refused)."""
    h = hashlib.sha256()
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        h.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        h.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def lattice_digest(variant: Variant) -> str:
    """SHA-256 of the variant's lattice settings (sorted JSON): ``model.json`` stores it beside the
    variant, so a record whose lattice was edited (another lattice, the same number of weights) is refused."""
    return hashlib.sha256(json.dumps(variant.to_dict()["lattice"], sort_keys=True).encode()).hexdigest()


def read_metadata(json_path: str | Path) -> dict:
    """A run's ``model.json``; unreadable or invalid JSON is a ValueError naming the file."""
    try:
        with open(json_path, encoding="utf-8") as fh:
            metadata = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{json_path}: not a readable model record ({exc})") from None
    if not isinstance(metadata, dict):
        raise ValueError(f"{json_path}: a model record is a JSON object, got {type(metadata).__name__}")
    return metadata


def load_checkpoint(pt_path: str | Path, json_path: str | Path, device: torch.device
                    ) -> tuple[RewardNet, Variant, dict]:
    """Rebuild the network from the JSON metadata and load the weights with ``weights_only=True``.

    The record must match the weights and its own lattice (``state_dict_sha256``,
    ``lattice_sha256``); an unreadable file or a mismatch is a ValueError naming the file."""
    metadata = read_metadata(json_path)
    for key in ("variant", "channel_names", "n_states", "state_dict_sha256", "lattice_sha256"):
        if key not in metadata:
            raise ValueError(f"{json_path}: checkpoint metadata lacks {key!r}")
    variant = Variant.from_dict(metadata["variant"], where=f"{json_path}:variant")
    if lattice_digest(variant) != metadata["lattice_sha256"]:
        raise ValueError(f"{json_path}: the variant's lattice is not the lattice the model was trained on "
                         "(lattice_sha256 differs): the record was edited")
    try:
        state_dict = torch.load(pt_path, map_location="cpu", weights_only=True)
    except (OSError, EOFError, RuntimeError, ValueError, pickle.UnpicklingError) as exc:
        raise ValueError(f"{pt_path}: cannot read the state dict ({type(exc).__name__}: {exc}); the file is "
                         "truncated or damaged") from None
    if state_dict_digest(state_dict) != metadata["state_dict_sha256"]:
        raise ValueError(f"{pt_path}: its weights are not the ones {json_path} records (state_dict_sha256 differs)")
    return restore_network(variant, metadata, state_dict, device, where=str(json_path)), variant, metadata
