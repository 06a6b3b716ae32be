"""Training the reward network with the MaxEnt (or mse) objective.

Objectives (``TrainConfig.loss``), per window, with ``log pi_t`` the soft value
iteration's policy on the network's reward and the demonstration projected onto the
lattice (:func:`medirl.lattice.expert_states`):

``maxent``
    expert-path negative log-likelihood ``L = -sum_{t=0..H-1} log pi_t(a_t | s_t)``,
    averaged over the windows of a batch. At ``gamma = 1`` the policy is the MaxEnt
    path distribution ``P(path) ∝ exp(sum_t R(s_t))`` and ``dL/dR = E[mu] - mu_D``
    (expected minus demonstrated state visitation; Wulfmeier et al. 2015, Eq. 8 with
    the sign of a loss), which autograd back-propagates into the network. At
    ``gamma < 1`` it is the exact likelihood of the demonstrated actions under the
    discounted soft policy. A demonstration starts at the start state, so the loss reads
    the policy only within ``t`` moves of it at step ``t``: the recursion runs over those
    states alone (:func:`medirl.reachable.start_policy`, the same rows and gradient as
    :func:`medirl.mdp.soft_value_iteration`'s table).
``mse``
    mean squared error between the expected state visitation ``E[mu]``
    (:func:`medirl.mdp.state_visitation` over :func:`~medirl.mdp.soft_value_iteration`'s
    whole table, visits summed over t = 0..H) and the
    demonstrated visitation ``mu_D`` (visits of the projected path), averaged over
    states and windows — the "visitation" reading of the replication's MSE ablation.

Optimisation: Adam (learning rate, weight decay) over shuffled mini-batches, one
validation pass per epoch, early stopping after ``patience`` epochs without a lower
validation loss, best weights restored. Determinism: the initialisation is drawn
from ``torch.manual_seed(seed)`` inside a forked RNG (the caller's global state is
untouched) on the CPU, shuffling from its own ``torch.Generator``; on CPU the same
seed and thread count give bit-identical losses.

What training gives: a :class:`TrainedModel` (the network with its kept weights, the
lattice built once for the run, the run's :class:`~medirl.record.RunRecord`), which
forecasting takes as it is (:func:`medirl.scoring.score_run`); :func:`save_run` writes a
run's files and :func:`load_checkpoint` gives the same object back from them.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
import pickle
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
import pandas as pd
import torch

from medirl.features import channel_names, compute_features, mirror_features
from medirl.fileio import atomic_write
from medirl.footprint import mapped_allocations
from medirl.lattice import HORIZON, Geometry, Lattice, build_lattice, expert_states, mirror_path, window_geometry
from medirl.layout import LOSSES_CSV, MODEL_JSON, MODEL_PT, RunKey
from medirl.mdp import soft_value_iteration, state_visitation
from medirl.model import RewardNet, build_reward_net
from medirl.optim import FusedAdam
from medirl.reachable import ReachablePlan, start_policy
from medirl.record import LOSS_COLUMNS, RunRecord, read_losses, read_record, rerun_advice, training_digest
from medirl.settings import FeatureConfig, TrainConfig
from medirl.variant import Variant

if TYPE_CHECKING:
    from medirl.scene import SceneMaps
    from medirl.data.windows import Windows

__all__ = ["TrainedModel", "TrainResult", "train_variant", "trained_run", "save_run", "load_checkpoint", "prepare_inputs",
           "batch_loss", "state_dict_digest", "build_model"]

FEATURE_CHUNK = 2048
"""Windows per feature chunk (bounds the (windows × states × channels) temporaries)."""
EVAL_CHUNK = 1024
"""Windows per forward pass when computing the validation loss."""
STATS_CHUNK = 2 ** 20
"""Rows (window × state or block) per float64 chunk of the channel statistics."""


@dataclass(frozen=True)
class TrainedModel:
    """A trained reward network and what forecasting with it needs: returned by
    :func:`train_variant` and :func:`load_checkpoint`, forecast by :func:`medirl.scoring.score_run`."""

    net: RewardNet
    """The network with its kept (best) weights, in eval mode on its device."""
    lattice: Lattice
    """The variant's lattice, built once per run: training, forecasting and the figures all use this one."""
    record: RunRecord
    """The run's record (``model.json``)."""

    @property
    def variant(self) -> Variant:
        """The variant the network was trained as (:attr:`RunRecord.variant`)."""
        return self.record.variant

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The weights and normalisation buffers on the CPU (what ``model.pt`` holds)."""
        return {k: v.detach().cpu() for k, v in self.net.state_dict().items()}


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train_variant` returns."""

    model: TrainedModel
    """The trained model (its record has no scoring fields yet)."""
    history: tuple[dict, ...]
    """One row per epoch: ``epoch`` (1-based), ``train_loss``, ``val_loss`` (:data:`medirl.record.LOSS_COLUMNS`)."""


def prepare_inputs(net: RewardNet, windows: "Windows", lattice: Lattice, geometry: Geometry,
                   cfg: FeatureConfig, scene_maps: "SceneMaps | None" = None, mirror: bool = False) -> torch.Tensor:
    """Raw (un-normalised) network inputs ``net.reduce(features)`` for all windows, on the CPU.

    Features are computed chunk by chunk so the full ``(N, S, C)`` map of a large
    split never has to be held at once when the dense network pools it, and each chunk's
    inputs are written into the one output tensor (a list of chunks concatenated at the end
    would hold every input twice). ``mirror``: followed by the inputs of the windows' mirror
    images (:func:`medirl.features.mirror_features`, flipped before the dense pooling), ``(2 N, ...)``.
    """
    n, device = len(windows), net.feature_mean.device
    inputs = None
    for rows, part in windows.chunks(FEATURE_CHUNK):
        features, _ = compute_features(part, lattice, geometry.take(rows), cfg, scene_maps=scene_maps)
        with torch.no_grad():
            reduced = net.reduce(torch.from_numpy(features).to(device))
            if inputs is None:
                inputs = torch.empty((2 * n if mirror else n, *reduced.shape[1:]), dtype=reduced.dtype)
            inputs[rows] = reduced
            if mirror:
                flipped = np.ascontiguousarray(mirror_features(features, lattice, cfg))
                inputs[n + rows.start:n + rows.stop] = net.reduce(torch.from_numpy(flipped).to(device))
    if inputs is None:
        raise ValueError("prepare_inputs: no windows")
    return inputs


def _channel_stats(reduced: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-channel mean and std (float64 accumulation) over every window and state/block.

    Two passes over chunks of :data:`STATS_CHUNK` rows, each converted to float64 on its own:
    a float64 copy of the whole set would be twice its size again."""
    flat = reduced.reshape(-1, reduced.shape[-1])
    chunks = range(0, len(flat), STATS_CHUNK)
    total = sum(flat[lo:lo + STATS_CHUNK].double().sum(dim=0) for lo in chunks)
    mean = total / len(flat)
    squares = sum((flat[lo:lo + STATS_CHUNK].double() - mean).square_().sum(dim=0) for lo in chunks)
    return mean.float(), (squares / len(flat)).sqrt_().float()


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
    # In place: the inputs are this function's own, and a normalised copy beside them would double them.
    encoded = net.normalise_(reduced.to(device))
    return encoded, torch.from_numpy(states).to(device), torch.from_numpy(actions).to(device)


def batch_loss(net: RewardNet, encoded: torch.Tensor, states: torch.Tensor, actions: torch.Tensor,
               next_state: torch.Tensor, start_index: int, cfg: TrainConfig) -> torch.Tensor:
    """Mean objective over a batch (module docstring); ``states`` (B, H+1), ``actions`` (B, H)."""
    reward = net.reward_from_encoded(encoded)
    action_reward = net.action_reward_from_encoded(encoded)
    batch = torch.arange(len(states), device=states.device)[:, None]
    if cfg.loss == "maxent":
        # A demonstration starts at the start state: its step-t state is within t moves of it, so the
        # recursion over those states alone gives every row the loss reads (medirl.reachable).
        policy = start_policy(reward, ReachablePlan.of(next_state, start_index, HORIZON), cfg.gamma, action_reward)
        steps = torch.arange(HORIZON, device=states.device)[None, :]
        rows = policy.rows(batch, steps, states[:, :HORIZON])  # (B, H, A)
        return -rows.gather(-1, actions.unsqueeze(-1)).squeeze(-1).sum(dim=1).mean()
    log_policy = soft_value_iteration(reward, next_state, HORIZON, cfg.gamma, action_reward)  # (B, H, S, A)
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


def build_model(variant: Variant, n_channels: int, lattice: Lattice, seed: int) -> RewardNet:
    """The variant's reward network on ``lattice``, initialised from ``seed``. Torch's global
    generator is left as it was."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return build_reward_net(variant.model, n_channels, lattice.coords, len(lattice.actions))


def train_variant(train: "Windows", val: "Windows", variant: Variant, run: RunKey, device: torch.device,
                  progress: Callable[[str], None] = print, scene_maps: "SceneMaps | None" = None) -> TrainResult:
    """Train ``variant``'s reward network on ``train`` as run ``run`` (its seed seeds everything), early-stopping on ``val``.

    ``scene_maps`` (:func:`medirl.scene.load_scene_maps`) feeds the ``scene`` channels.

    Returns the model with its best-validation weights (training loss decides when ``val`` is
    empty), its lattice and its record, and the per-epoch history.
    """
    if len(train) == 0:
        raise ValueError("train_variant: the training set is empty")
    if variant.requires_z and not train.has_z:
        raise ValueError("train_variant: the variant needs the height z (state_dims has z) but the data has none")
    cfg = variant.train
    started = time.perf_counter()
    lattice = build_lattice(variant.lattice)  # once per run: every window set, the forecast and the figures share it
    names = channel_names(variant.features)
    net = build_model(variant, len(names), lattice, run.seed).to(device)
    has_val = len(val) > 0
    # The inputs and their temporaries mapped on their own (medirl.footprint.mapped_allocations): freed, they go
    # back to the system instead of staying resident in the heap the training steps reuse.
    with mapped_allocations():
        train_data = _demonstrations(net, train, lattice, variant, device, scene_maps, fit_normalisation=True)
        val_data = _demonstrations(net, val, lattice, variant, device, scene_maps) if has_val else None
    next_state = lattice.next_state.to(device)
    # The fused kernel is ~4x faster than the per-tensor loop on a 12 M-parameter net
    # (the paper-width layers) and is elementwise, hence just as deterministic;
    # FusedAdam runs it without torch.optim's 1.3 s compiler-stack import (medirl.optim).
    optimiser = FusedAdam(net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
    generator = torch.Generator().manual_seed(run.seed)
    history: list[dict] = []
    epoch_seconds: list[float] = []
    best = (math.inf, 0, copy.deepcopy(net.state_dict()) if cfg.early_stopping else None)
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
        if not cfg.early_stopping:  # the last epoch's weights are kept as they are: nothing to copy
            best = (monitored, epoch, None)
        elif monitored < best[0]:
            best = (monitored, epoch, copy.deepcopy(net.state_dict()))
        epoch_seconds.append(time.perf_counter() - epoch_start)
        progress(f"epoch {epoch}/{cfg.epochs} train_loss {train_loss:.4f} val_loss {val_loss:.4f} "
                 f"best_epoch {best[1]} ({epoch_seconds[-1]:.1f} s)")
        if cfg.early_stopping and epoch - best[1] >= cfg.patience:
            progress(f"early stop: no lower {'validation' if has_val else 'training'} loss for {cfg.patience} epochs")
            break
    if best[2] is not None:
        net.load_state_dict(best[2])
    net.eval()
    record = RunRecord(
        run=run, variant=variant, channel_names=tuple(names), n_states=lattice.n_states,
        state_dict_sha256=state_dict_digest(net.state_dict()), training_sha256=training_digest(variant),
        epochs_run=len(history), best_epoch=best[1], best_loss=best[0],
        monitored="val_loss" if has_val else "train_loss", n_train=len(train), n_val=len(val),
        train_seconds=time.perf_counter() - started, epoch_seconds=tuple(epoch_seconds),
        torch_version=torch.__version__, device=str(device), n_test=None, forecast_seconds=None)
    return TrainResult(model=TrainedModel(net=net, lattice=lattice, record=record), history=tuple(history))


def save_run(result: TrainResult, folder: str | os.PathLike, *, keep_weights: bool, n_test: int | None = None,
             forecast_seconds: float | None = None) -> RunRecord:
    """Write a run's files into ``folder`` (its :meth:`~medirl.layout.RunKey.train_dir`), each atomically:
    the per-epoch losses (:data:`~medirl.layout.LOSSES_CSV`), with ``keep_weights`` the state dict
    (:data:`~medirl.layout.MODEL_PT`), and the record (:data:`~medirl.layout.MODEL_JSON`) with the
    scoring's ``n_test`` and ``forecast_seconds`` (None: not scored). The one writer of a run record;
    returns it."""
    folder = Path(folder)
    record = dataclasses.replace(result.model.record, n_test=n_test, forecast_seconds=forecast_seconds)
    losses = pd.DataFrame(list(result.history), columns=list(LOSS_COLUMNS))
    atomic_write(folder / LOSSES_CSV, lambda tmp: losses.to_csv(tmp, index=False))
    if keep_weights:
        atomic_write(folder / MODEL_PT, lambda tmp: torch.save(result.model.state_dict(), tmp))
    # The record last: a folder with a record has every file the record describes.
    atomic_write(folder / MODEL_JSON, lambda tmp: tmp.write_text(record.to_json()))
    return record


def trained_run(source: RunKey, variant: Variant, run: RunKey, device: torch.device) -> TrainResult:
    """Run ``run`` of ``variant`` with the network run ``source`` trained (:meth:`medirl.study.Study.trained_by`):
    its checkpoint loaded (:func:`load_checkpoint`, paths relative to the study folder), its losses as the history,
    its record as ``run``'s with ``variant``'s forecast settings and :attr:`~medirl.record.RunRecord.trained_by`.

    ``variant`` must have been trained as ``source`` was (its :func:`~medirl.record.training_digest`) and ``run``
    must have ``source``'s seed, else a ValueError naming ``source``'s record: trained with the same seed, the two
    networks are the same, so this is the result :func:`train_variant` would give, without the epochs."""
    model = load_checkpoint(source.model_pt(), source.model_json(), device)
    if training_digest(variant) != model.record.training_sha256 or run.seed != source.seed:
        raise ValueError(f"{source.model_json()}: {run.path()} cannot forecast with this network: its seed or its "
                         f"lattice, features, model or train settings are not those this run was trained with")
    losses = read_losses(source.losses_csv())
    record = dataclasses.replace(model.record, run=run, variant=variant, cv_blend_fit=None, deterministic_choice=None,
                                 trained_by=source,
                                 train_seconds=0.0, epoch_seconds=(), n_test=None, forecast_seconds=None)
    return TrainResult(model=dataclasses.replace(model, record=record), history=tuple(losses.to_dict("records")))


def candidate_networks(run: RunKey, variant: Variant, device: torch.device) -> list[TrainedModel]:
    """The kept networks of the entries ``variant``'s ``deterministic_from`` names, trained in ``run``'s cell with
    its seed (their checkpoints, paths relative to the study folder; :func:`medirl.scoring.choose_deterministic`)."""
    return [load_checkpoint(source.model_pt(), source.model_json(), device)
            for source in (dataclasses.replace(run, method=name) for name in variant.predict.deterministic_from)]


def chosen_network(record: RunRecord, device: torch.device, beside: str | os.PathLike) -> TrainedModel | None:
    """The kept network that gives the deterministic forecast of the run of ``record`` where its choice
    (:attr:`~medirl.record.RunRecord.deterministic_choice`) took another entry's, else None
    (:func:`medirl.scoring.score_run`'s ``deterministic``): the chosen entry's checkpoint of the same seed
    beside the run's own, ``beside`` (``.../<entry>/seed<k>/model.pt``)."""
    choice = record.deterministic_choice
    if choice is None or not choice.chose_other:
        return None
    own = Path(beside).parent
    folder = own.parent.parent / choice.chosen / own.name
    pt, meta = folder / MODEL_PT, folder / MODEL_JSON
    if not pt.is_file() or not meta.is_file():
        raise ValueError(f"{beside}: its deterministic forecast is {choice.chosen}'s network (deterministic_choice), "
                         f"whose kept {pt} or {meta} is missing; {rerun_advice(dataclasses.replace(record.run, method=choice.chosen).model_json())}")
    model = load_checkpoint(pt, meta, device)
    if dataclasses.replace(model.record.run, method=record.run.method) != record.run:
        raise ValueError(f"{meta}: not the run {choice.chosen} of {record.run.path()}'s cell and seed")
    return model


def state_dict_digest(state_dict: dict[str, torch.Tensor]) -> str:
    """SHA-256 over a state dict's names, dtypes, shapes and bytes, in name order (the run record
    stores it, so a ``model.pt`` that is not the one trained with the record is refused)."""
    h = hashlib.sha256()
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        h.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        h.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def _read_state_dict(pt_path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """The state dict in ``pt_path`` (``weights_only=True``); an unreadable file is a ValueError naming it."""
    try:
        return torch.load(pt_path, map_location="cpu", weights_only=True)
    except (OSError, EOFError, RuntimeError, ValueError, pickle.UnpicklingError) as exc:
        raise ValueError(f"{pt_path}: cannot read the state dict ({type(exc).__name__}: {exc}); the file is "
                         f"truncated or damaged: {rerun_advice(pt_path)}") from None


def load_checkpoint(pt_path: str | os.PathLike, json_path: str | os.PathLike, device: torch.device) -> TrainedModel:
    """The kept model of a run: its record (:func:`medirl.record.read_record`), the network rebuilt
    on the record's lattice with the weights loaded with ``weights_only=True``, in eval mode on ``device``.

    The record must match the weights and its own lattice (``state_dict_sha256``,
    ``training_sha256``, ``n_states``); an unreadable file or a mismatch is a ValueError naming the file."""
    record = read_record(json_path)
    if training_digest(record.variant) != record.training_sha256:
        raise ValueError(f"{json_path}: the variant's lattice, features, model or train settings are not those "
                         f"the model was trained with (training_sha256 differs): the record was edited; "
                         f"{rerun_advice(json_path)}")
    state_dict = _read_state_dict(pt_path)
    if state_dict_digest(state_dict) != record.state_dict_sha256:
        raise ValueError(f"{pt_path}: its weights are not the ones {json_path} records (state_dict_sha256 differs); "
                         f"{rerun_advice(json_path)}")
    lattice = build_lattice(record.variant.lattice)
    if lattice.n_states != record.n_states:
        raise ValueError(f"{json_path}: n_states {record.n_states} does not match the lattice "
                         f"of its variant ({lattice.n_states})")
    net = build_model(record.variant, len(record.channel_names), lattice, record.run.seed)
    net.load_state_dict(state_dict)
    return TrainedModel(net=net.to(device).eval(), lattice=lattice, record=record)
