"""``python -m medirl.bench``: throughput of the MaxEnt core and of a paper-width training step.

What is measured (CPU, ``torch.get_num_threads()`` threads, printed, or
``--threads N``; the best of ``repeats`` wall-clock runs after one warm-up, so a
busy machine inflates the numbers less; on a machine with more runnable
processes than cores use ``--threads 1``, since torch's threads then wait on
each other and 2 threads ran 5x slower than 1 in our measurements):

(a) ``medirl.mdp``: :func:`~medirl.mdp.soft_value_iteration` followed by
    :func:`~medirl.mdp.state_visitation` on an ``side`` × ``side`` lattice with
    the project's 9 actions (8 king moves plus stay, :data:`medirl.lattice.ACTIONS`;
    moves off the border unavailable), horizon H, a batch of B reward maps, float32.
    Throughput is in *state–action updates per second*: one update is one
    ``(t, s, a)`` term of either recursion, so one call does ``2 · B · H · S · A``.
    Timed without gradients ("inference") and with the backward pass of a loss on
    the visitation ("training": the gradient flows through both recursions).
(b) the per-state Python-loop oracle (:mod:`medirl.mdp_reference`) on a smaller
    batch and horizon, normalised per update, reported as a ratio.
(c) the plain vectorised reference written the obvious way
    (:func:`~medirl.mdp_reference.plain_soft_value_iteration`: one ``value[..., next_state]``
    gather plus ``torch.logsumexp`` per step; :func:`~medirl.mdp_reference.plain_state_visitation`:
    one gather over the predecessor table per step; autograd for the gradient), reported
    as a ratio.
(d) training throughput in windows per second of one optimiser step of
    :func:`medirl.train.batch_loss` with the paper-width network
    (:func:`medirl.model.build_reward_net` with the default :class:`~medirl.settings.ModelConfig`,
    hidden 4096 → 2048) on the default lattice (:class:`~medirl.settings.LatticeConfig`),
    random inputs and random feasible expert paths, fused Adam as in training.
(e) the rollout sampler :func:`medirl.mdp.sample_paths` (inverse-CDF, one uniform per move)
    against :func:`~medirl.mdp_reference.plain_sample_paths` (``torch.multinomial``), in
    lattice *moves per second*: ``sample_batch`` windows × ``sample_draws`` rollouts × H = 12
    moves on the default lattice, float32 policies of random rewards.

``--quick`` runs tiny sizes (a smoke test in seconds); ``--json`` appends one
machine-readable line with every number.

``python -m medirl.bench overhead [--study-dir DIR] [--subset NAME] [--json]`` instead
reads a finished study's ``benchmarks/`` and ``model.json`` files and reports the
per-job overhead of its model jobs and the seconds per job type (:mod:`medirl.jobtimes`).

``python -m medirl.bench forecast --windows NPZ [--model PT | --variant extended] [--n 500] [--rounds 3] [--json]``
times (f), the forecast on real windows: the test windows of a window file (a cell's draw
``resources/draws/...``) forecast and scored as a model job does (:func:`medirl.scoring.score_run`:
the deterministic forecast, the study's sampler of ``oversample`` draws reduced to K, the
``kde_samples`` draws of the KDE-NLL, the per-window errors) by a kept model (``--model``) or the
variant of ``config/config.yaml`` with an untrained network (whose near-uniform policy visits
more states than a trained one's, so it forecasts slower), and by the ``cv_sampled`` baseline
fitted on the file's training windows, in windows per second; and each by its plain reference
(:mod:`medirl.predict_reference`: the forecast draw by draw), with the ratio: ``--rounds`` rounds
of the four, each path's best round, each ratio the median over the rounds of its two runs'
ratio within a round (run one after the other, so that both see the machine alike).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
import yaml

from medirl.configuration import check, parse_config
from medirl import jobtimes
from medirl.data.windows import SplitData
from medirl.features import channel_names
from medirl.lattice import ACTIONS, HORIZON, build_lattice
from medirl.mdp import sample_paths, soft_value_iteration, state_visitation
from medirl.mdp_reference import (plain_sample_paths, plain_soft_value_iteration, plain_state_visitation,
                                  soft_value_iteration_loops, state_visitation_loops)
from medirl.metrics import forecast_errors
from medirl.model import build_reward_net
from medirl.optim import FusedAdam
from medirl.predict import forecast
from medirl.predict_reference import reference_baseline_forecast, reference_forecast
from medirl.scene import SceneMaps, load_scene_maps
from medirl.scoring import baseline_forecast
from medirl.settings import FeatureConfig, LatticeConfig, ModelConfig, TrainConfig
from medirl.study import Study
from medirl.train import TrainedModel, batch_loss, build_model, load_checkpoint

__all__ = ["BenchConfig", "lattice_next_state", "run", "time_forecasts", "main"]

#: The stochastic baseline (f) times beside the variant.
CV_SAMPLED = "cv_sampled"


@dataclass(frozen=True)
class BenchConfig:
    """Problem sizes of the benchmark."""

    side: int = 32
    """Edge of the square lattice of (a)-(c), in cells (S = side²)."""
    horizon: int = 30
    """Moves H of (a) and (c)."""
    batch: int = 256
    """Reward maps per call in (a) and (c)."""
    gamma: float = 0.9
    """Discount of (a)-(c) (< 1, so the discounting multiply is part of the work)."""
    oracle_batch: int = 1
    """Reward maps given to the Python-loop oracle (b)."""
    oracle_horizon: int = 2
    """Moves of the Python-loop oracle (b); its time is normalised per update."""
    train_batch: int = 32
    """Windows per optimiser step in (d) (the training default)."""
    train_steps: int = 3
    """Optimiser steps timed per repeat in (d)."""
    sample_batch: int = 256
    """Windows of the sampler timing (e)."""
    sample_draws: int = 200
    """Rollouts per window in (e)."""
    repeats: int = 3
    """Timed runs per measurement after one warm-up; the fastest is reported."""

    def __post_init__(self) -> None:
        check(0.0 < self.gamma <= 1.0, "gamma", f"must lie in (0, 1], got {self.gamma}")
        for f in fields(self):
            if f.name != "gamma":
                least = 2 if f.name == "side" else 1
                check(getattr(self, f.name) >= least, f.name, f"must be >= {least}, got {getattr(self, f.name)}")

    @classmethod
    def from_dict(cls, d: dict, where: str = "bench") -> "BenchConfig":
        """Build from a mapping; unknown keys or bad values raise ``ValueError`` naming the key."""
        return parse_config(cls, d, where)


QUICK = BenchConfig(side=6, horizon=5, batch=4, oracle_batch=1, oracle_horizon=2, train_batch=4, train_steps=1,
                    sample_batch=4, sample_draws=10, repeats=1)
"""Tiny sizes for ``--quick`` (the test suite's smoke run)."""


def lattice_next_state(side: int) -> torch.Tensor:
    """``(side², 9)`` table of the square lattice, actions :data:`medirl.lattice.ACTIONS`, -1 off the border.

    State ``i * side + j`` is cell ``(i, j)``; every action is a shift, so each
    maps distinct states to distinct successors.
    """
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    cells = np.stack([i.ravel(), j.ravel()], axis=1)
    target = cells[:, None, :] + ACTIONS[None, :, :]
    inside = ((target >= 0) & (target < side)).all(axis=-1)
    index = target[..., 0] * side + target[..., 1]
    return torch.from_numpy(np.where(inside, index, -1))


def _best_seconds(fn: Callable[[], object], repeats: int) -> float:
    """Fastest of ``repeats`` timed calls after one untimed warm-up call."""
    fn()
    best = math.inf
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def _core_timings(
    soft_vi: Callable, visitation: Callable, reward: torch.Tensor, next_state: torch.Tensor,
    start: torch.Tensor, cfg: BenchConfig,
) -> dict[str, float]:
    """Seconds per call without gradients and with a backward pass through both recursions."""
    weights = torch.linspace(-1.0, 1.0, reward.shape[-1])

    def inference() -> None:
        with torch.no_grad():
            visitation(soft_vi(reward, next_state, cfg.horizon, cfg.gamma), next_state, start)

    def training() -> None:
        leaf = reward.detach().requires_grad_(True)
        visits = visitation(soft_vi(leaf, next_state, cfg.horizon, cfg.gamma), next_state, start)
        (visits * weights).sum().backward()

    return {"inference_s": _best_seconds(inference, cfg.repeats), "training_s": _best_seconds(training, cfg.repeats)}


def _oracle_seconds_per_update(reward: torch.Tensor, next_state: torch.Tensor, start: torch.Tensor,
                               cfg: BenchConfig) -> float:
    """Seconds per state–action update of the per-state Python loops (b)."""
    table, start_list = next_state.tolist(), start.tolist()
    rewards = reward[: cfg.oracle_batch].tolist()

    def loops() -> None:
        for row in rewards:
            log_policy = soft_value_iteration_loops(row, table, cfg.oracle_horizon, cfg.gamma)
            state_visitation_loops(log_policy, table, start_list)

    n_updates = 2 * len(rewards) * cfg.oracle_horizon * next_state.numel()
    return _best_seconds(loops, cfg.repeats) / n_updates


def _random_expert_paths(next_state: torch.Tensor, start_index: int, n_paths: int,
                         generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Random feasible lattice paths ``(n, H+1)`` states and ``(n, H)`` actions from the start state."""
    state = torch.full((n_paths,), start_index, dtype=torch.long)
    states, actions = [state], []
    for _ in range(HORIZON):
        available = (next_state[state] >= 0).float()
        action = torch.multinomial(available, 1, generator=generator).squeeze(-1)
        state = next_state[state, action]
        states.append(state)
        actions.append(action)
    return torch.stack(states, dim=1), torch.stack(actions, dim=1)


def _training_throughput(cfg: BenchConfig, generator: torch.Generator) -> dict[str, float]:
    """(d): windows per second of optimiser steps of :func:`medirl.train.batch_loss`, per loss."""
    lattice = build_lattice(LatticeConfig())
    n_channels = len(channel_names(FeatureConfig()))
    net = build_reward_net(ModelConfig(), n_channels, lattice.coords)
    features = torch.randn(cfg.train_batch, lattice.n_states, n_channels, generator=generator)
    with torch.no_grad():
        encoded = net.normalise(net.reduce(features))
    states, actions = _random_expert_paths(lattice.next_state, lattice.start_index, cfg.train_batch, generator)
    optimiser = FusedAdam(net.parameters(), lr=1e-3)
    result = {
        "train_states": lattice.n_states,
        "train_parameters": sum(p.numel() for p in net.parameters()),
        "train_input": encoded[0].numel(),
    }
    for loss_name in ("maxent", "mse"):
        train_cfg = TrainConfig(loss=loss_name, batch_size=cfg.train_batch)

        def steps() -> None:
            for _ in range(cfg.train_steps):
                loss = batch_loss(net, encoded, states, actions, lattice.next_state, lattice.start_index, train_cfg)
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()

        seconds = _best_seconds(steps, cfg.repeats)
        result[f"train_{loss_name}_windows_per_s"] = cfg.train_batch * cfg.train_steps / seconds

    # The MaxEnt core's share of a step: soft value iteration with its backward pass alone.
    reward = torch.randn(cfg.train_batch, lattice.n_states, generator=generator)

    def core_only() -> None:
        leaf = reward.clone().requires_grad_(True)
        log_policy = soft_value_iteration(leaf, lattice.next_state, HORIZON, TrainConfig().gamma)
        log_policy[torch.arange(cfg.train_batch)[:, None], torch.arange(HORIZON), states[:, :-1], actions].sum().backward()

    result["train_core_windows_per_s"] = cfg.train_batch / _best_seconds(core_only, cfg.repeats)
    return result


def _sampler_throughput(cfg: BenchConfig, generator: torch.Generator) -> dict[str, float]:
    """(e): moves per second of :func:`medirl.mdp.sample_paths` and of the multinomial reference."""
    lattice = build_lattice(LatticeConfig())
    reward = torch.randn(cfg.sample_batch, lattice.n_states, generator=generator)
    with torch.no_grad():
        log_policy = soft_value_iteration(reward, lattice.next_state, HORIZON, TrainConfig().gamma)
    start = torch.full((cfg.sample_batch,), lattice.start_index, dtype=torch.long)
    moves = cfg.sample_batch * cfg.sample_draws * HORIZON
    result: dict[str, float] = {"sample_moves": moves, "sample_states": lattice.n_states}
    for name, sampler in (("sampler", sample_paths), ("multinomial", plain_sample_paths)):
        seconds = _best_seconds(lambda: sampler(log_policy, lattice.next_state, start, cfg.sample_draws,
                                                torch.Generator().manual_seed(0)), cfg.repeats)
        result[f"{name}_moves_per_s"] = moves / seconds
    result["sampler_speedup"] = result["sampler_moves_per_s"] / result["multinomial_moves_per_s"]
    return result


def run(cfg: BenchConfig, seed: int = 0) -> dict[str, float | int | str]:
    """Run (a)-(e) and return every number (see the module docstring for the definitions)."""
    generator = torch.Generator().manual_seed(seed)
    next_state = lattice_next_state(cfg.side)
    n_states, n_actions = next_state.shape
    reward = torch.randn(cfg.batch, n_states, generator=generator)
    start = torch.zeros(n_states)
    start[(cfg.side // 2) * cfg.side + cfg.side // 2] = 1.0  # the centre cell
    n_updates = 2 * cfg.batch * cfg.horizon * n_states * n_actions

    # Guard: the three implementations compute the same thing on this problem.
    with torch.no_grad():
        ours = state_visitation(soft_value_iteration(reward, next_state, cfg.horizon, cfg.gamma), next_state, start)
        plain = plain_state_visitation(
            plain_soft_value_iteration(reward, next_state, cfg.horizon, cfg.gamma), next_state, start
        )
    if not torch.allclose(ours, plain, rtol=1e-4, atol=1e-4):
        raise RuntimeError("bench: medirl.mdp and the plain reference disagree; the timings would be meaningless")

    result: dict[str, float | int | str] = {
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "states": n_states,
        "actions": n_actions,
        "horizon": cfg.horizon,
        "batch": cfg.batch,
        "updates_per_call": n_updates,
    }
    for name, soft_vi, visitation in (
        ("mdp", soft_value_iteration, state_visitation),
        ("plain", plain_soft_value_iteration, plain_state_visitation),
    ):
        timings = _core_timings(soft_vi, visitation, reward, next_state, start, cfg)
        result[f"{name}_inference_s"] = timings["inference_s"]
        result[f"{name}_training_s"] = timings["training_s"]
        result[f"{name}_inference_updates_per_s"] = n_updates / timings["inference_s"]
        result[f"{name}_training_updates_per_s"] = n_updates / timings["training_s"]
    result["oracle_updates_per_s"] = 1.0 / _oracle_seconds_per_update(reward, next_state, start, cfg)
    result["speedup_vs_oracle"] = result["mdp_inference_updates_per_s"] / result["oracle_updates_per_s"]
    result["speedup_vs_plain_inference"] = result["plain_inference_s"] / result["mdp_inference_s"]
    result["speedup_vs_plain_training"] = result["plain_training_s"] / result["mdp_training_s"]
    result.update(_training_throughput(cfg, generator))
    result.update(_sampler_throughput(cfg, generator))
    return result


def _report_lines(r: dict) -> list[str]:
    return [
        f"torch {r['torch']}, {r['threads']} CPU thread(s) (torch.get_num_threads())",
        f"(a) medirl.mdp, {r['states']} states x {r['actions']} actions (8 king moves + stay), "
        f"H={r['horizon']}, batch {r['batch']}, float32, {r['updates_per_call']:.3g} updates per call",
        f"    inference {r['mdp_inference_s'] * 1e3:9.1f} ms  {r['mdp_inference_updates_per_s']:.3g} updates/s",
        f"    training  {r['mdp_training_s'] * 1e3:9.1f} ms  {r['mdp_training_updates_per_s']:.3g} updates/s",
        f"(b) per-state Python loops: {r['oracle_updates_per_s']:.3g} updates/s; "
        f"medirl.mdp is {r['speedup_vs_oracle']:.0f}x faster",
        f"(c) plain gather + logsumexp: inference {r['plain_inference_s'] * 1e3:.1f} ms, "
        f"training {r['plain_training_s'] * 1e3:.1f} ms; medirl.mdp is {r['speedup_vs_plain_inference']:.2f}x "
        f"(inference) / {r['speedup_vs_plain_training']:.2f}x (training) faster",
        f"(d) training step, paper-width net ({r['train_parameters']:,} parameters, {r['train_input']} inputs, "
        f"{r['train_states']} states, H={HORIZON}): maxent {r['train_maxent_windows_per_s']:.1f} windows/s, "
        f"mse {r['train_mse_windows_per_s']:.1f} windows/s; soft value iteration + backward alone "
        f"{r['train_core_windows_per_s']:.0f} windows/s",
        f"(e) rollout sampler, {r['sample_moves']:.3g} lattice moves ({r['sample_states']} states, H={HORIZON}): "
        f"inverse CDF {r['sampler_moves_per_s']:.3g} moves/s, torch.multinomial {r['multinomial_moves_per_s']:.3g} "
        f"moves/s ({r['sampler_speedup']:.0f}x faster)",
    ]


def overhead_main(argv: list[str]) -> int:
    """``python -m medirl.bench overhead``: :mod:`medirl.jobtimes` on a finished study."""
    parser = argparse.ArgumentParser(prog="python -m medirl.bench overhead",
                                     description=jobtimes.__doc__.split("\n", 1)[0])
    parser.add_argument("--study-dir", default=".", help="the study's working folder (with benchmarks/, results/)")
    parser.add_argument("--subset", default=None, help="subset measured (default: the one with the fewest "
                                                       "training windows)")
    parser.add_argument("--json", action="store_true", help="append one JSON line with the overhead numbers")
    args = parser.parse_args(argv)
    try:
        times = jobtimes.job_times(args.study_dir)
        summary = jobtimes.model_overhead(args.study_dir, args.subset, times=times)
    except ValueError as exc:
        parser.exit(2, f"error: {exc}\n")
    for line in jobtimes.report_lines(summary, jobtimes.job_type_table(times)):
        print(line)
    if args.json:
        print(json.dumps(asdict(summary), sort_keys=True))
    return 0


#: The dataset catalogue beside a study config, read first (as the Snakefile reads it).
DATASETS_CONFIG = "datasets.yaml"


def _read_yaml(path: str) -> dict:
    """A YAML mapping from ``path``; an unreadable or non-mapping file is a ValueError naming it."""
    with open(path, encoding="utf-8") as fh:
        value = yaml.safe_load(fh) or {}
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a YAML mapping, got {type(value).__name__}")
    return value


def time_forecasts(data: SplitData, study: Study, variant_name: str, n: int,
                   scene_maps: SceneMaps | None = None, model: TrainedModel | None = None,
                   rounds: int = 3) -> dict[str, float | int | str]:
    """(f): windows per second of a variant's forecast and of the study's ``cv_sampled`` on the first
    ``n`` test windows of ``data``, each scored as its job scores it, and of their plain references
    (:mod:`medirl.predict_reference`) on the same windows, with the ratios.

    ``rounds`` rounds each time the four forecasts one after the other; a path's windows per
    second is its best round, and a ratio is the median over the rounds of the ratio within a
    round, whose two runs follow each other, so that a shared machine whose speed changes from
    minute to minute moves both of a ratio's terms alike.

    ``model``: a kept model (its variant, lattice and weights); None: ``variant_name``'s untrained
    network (seed 0), whose near-uniform policy visits more states than a trained one's."""
    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}")
    test = data.test.take(np.arange(min(n, len(data.test))))
    if model is None:
        variant = study.variants[variant_name].for_data(test.has_z)
        if variant.predict.fits_cv_blend:  # a run's fitted weight (medirl.blend) does not change the forecast's cost
            variant = replace(variant, predict=replace(variant.predict, cv_blend=0.5))
        lattice = build_lattice(variant.lattice)
        net = build_model(variant, len(channel_names(variant.features)), lattice, seed=0).eval()
    else:
        variant, lattice, net = model.record.forecast_variant, model.lattice, model.net  # its fitted weight
        variant_name = model.record.run.method
    entry = study.baselines[CV_SAMPLED]
    timings = {
        "forecast": lambda: forecast(net, variant, lattice, test, 0, torch.device("cpu"), scene_maps=scene_maps),
        "reference": lambda: reference_forecast(net, variant, lattice, test, 0, scene_maps=scene_maps),
        "cv_sampled": lambda: baseline_forecast(entry, data.train, test, study.sampler, seed=0)[0],
        "cv_sampled_reference": lambda: reference_baseline_forecast(entry, data.train, test, study.sampler, seed=0),
    }
    per_s: dict[str, list[float]] = {name: [] for name in timings}
    for _ in range(rounds):
        for name, run_forecast in timings.items():
            started = time.perf_counter()
            forecast_errors(run_forecast(), test)
            per_s[name].append(len(test) / (time.perf_counter() - started))

    def speedup(fast: str, plain: str) -> float:
        return float(np.median([f / p for f, p in zip(per_s[fast], per_s[plain])]))

    best = {name: max(values) for name, values in per_s.items()}
    return {"forecast_variant": variant_name, "forecast_windows": len(test), "forecast_states": lattice.n_states,
            "forecast_draws": variant.predict.draws, "forecast_kde_samples": variant.predict.kde_samples,
            "forecast_trained": model is not None, "forecast_rounds": rounds,
            "forecast_windows_per_s": best["forecast"], "reference_windows_per_s": best["reference"],
            "forecast_speedup": speedup("forecast", "reference"),
            "forecast_speedups": [f / p for f, p in zip(per_s["forecast"], per_s["reference"])],
            "cv_sampled_windows_per_s": best["cv_sampled"],
            "cv_sampled_reference_windows_per_s": best["cv_sampled_reference"],
            "cv_sampled_speedup": speedup("cv_sampled", "cv_sampled_reference")}


def forecast_main(argv: list[str]) -> int:
    """``python -m medirl.bench forecast``: (f), the forecast on real windows."""
    parser = argparse.ArgumentParser(prog="python -m medirl.bench forecast",
                                     description="(f) windows per second of a variant's forecast and of "
                                                 "cv_sampled on real test windows")
    parser.add_argument("--windows", required=True, help="a window file with test windows (resources/draws/...npz)")
    parser.add_argument("--dataset", default="eth_ucy", help="its dataset (for the scene maps; default eth_ucy)")
    parser.add_argument("--config", default="config/config.yaml",
                        help="the study whose variant and sampler are timed (its datasets from datasets.yaml beside it)")
    parser.add_argument("--variant", default="extended", help="an ablations entry of the config (default extended)")
    parser.add_argument("--model", default=None,
                        help="a kept model (results/train/.../model.pt, its model.json beside it) to time instead of "
                             "the variant's untrained network")
    parser.add_argument("--data-dir", default=None, help="the data folder of the scene maps (default: the config's "
                                                          "data_dir; a data mirror such as ../shared/data works too)")
    parser.add_argument("--n", type=int, default=500, help="test windows timed (default 500)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of the four forecasts (default 3): best windows/s, median ratio within a round")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    parser.add_argument("--json", action="store_true", help="append one JSON line with the numbers")
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(max(1, args.threads))
    if args.rounds < 1:
        parser.exit(2, f"error: --rounds {args.rounds}: need at least 1\n")
    try:
        config = {**_read_yaml(str(Path(args.config).parent / DATASETS_CONFIG)), **_read_yaml(args.config)}
        study = Study.from_config(config)
        model = None
        if args.model is not None:
            model = load_checkpoint(args.model, Path(args.model).with_name("model.json"), torch.device("cpu"))
            args.variant = model.record.run.method
        if args.variant not in study.variants:
            raise ValueError(f"--variant {args.variant!r}: not an ablations entry of {args.config} "
                             f"({list(study.variants)})")
        data = SplitData.load(args.windows)
        scene_maps = None
        features = (model.variant if model is not None else study.variants[args.variant]).features
        if "scene" in features.channels:
            scene_maps = load_scene_maps(study.datasets[args.dataset], args.data_dir or config.get("data_dir", "data"))
    except (OSError, ValueError) as exc:
        parser.exit(2, f"error: {exc}\n")
    result = time_forecasts(data, study, args.variant, args.n, scene_maps, model, rounds=args.rounds)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} CPU thread(s)")
    network = f"the kept model {args.model}" if model is not None else "an untrained network"
    print(f"(f) forecast of {result['forecast_windows']} test windows of {args.windows}: {result['forecast_variant']} "
          f"({network}, {result['forecast_states']} states, {result['forecast_draws']} draws reduced to K, "
          f"{result['forecast_kde_samples']} KDE draws) {result['forecast_windows_per_s']:.1f} windows/s, "
          f"{result['forecast_speedup']:.2f}x its plain reference ({result['reference_windows_per_s']:.1f}; per round "
          f"{', '.join(f'{r:.2f}x' for r in result['forecast_speedups'])}); "
          f"{CV_SAMPLED} {result['cv_sampled_windows_per_s']:.1f} windows/s, {result['cv_sampled_speedup']:.2f}x "
          f"its plain reference ({result['cv_sampled_reference_windows_per_s']:.1f}); best of {result['forecast_rounds']} "
          f"rounds, ratios the median of each round's", flush=True)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["overhead"]:
        return overhead_main(argv[1:])
    if argv[:1] == ["forecast"]:
        return forecast_main(argv[1:])
    parser = argparse.ArgumentParser(prog="python -m medirl.bench", description=__doc__.split("\n", 1)[0],
                                     epilog="python -m medirl.bench overhead --help: a finished study's job overhead; "
                                            "python -m medirl.bench forecast --help: (f), the forecast on real windows")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test that finishes in seconds")
    parser.add_argument("--json", action="store_true", help="append one JSON line with every number")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch CPU threads (default: leave torch.get_num_threads() as it is); "
                             "on a busy machine 1 avoids threads waiting on each other")
    args = parser.parse_args(argv)
    if args.threads is not None:
        if args.threads < 1:
            parser.error(f"--threads must be >= 1, got {args.threads}")
        torch.set_num_threads(args.threads)
    result = run(QUICK if args.quick else BenchConfig())
    for line in _report_lines(result):
        print(line, flush=True)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
