"""``python -m medirl <subcommand>``: the command-line entry point.

Subcommands are registered in ``build_parser`` (argparse sub-parsers), each with a
``func(args) -> int``; other modules add theirs there.

``baseline``: score a baseline on the full test set of a split::

    python -m medirl baseline --dataset eth_ucy --split eth --method cv \\
        --data-mirror ../shared/data --json

It fetches (mirror or public URL, checksum-verified) into ``--data-dir``, loads
the split (cached under ``--cache-dir``), and prints the summary; with ``--json``
the last line is one JSON object with ``n_windows, ade, fde, nl_ade, nl_fraction``, and for a
sampled baseline (``cv_sampled``: fitted on the split's training windows, with the study's
sampler) also its best-of-K ``ade_best20, fde_best20``.

``fetch``: make a dataset's files present and verified under ``--data-dir``, copying or
downloading again only those missing or whose checksum differs (the recovery for a changed
file under ``data/``: the study's checksum file stays as it is, so no finished job reruns)::

    python -m medirl fetch --dataset eth_ucy --data-mirror ../shared/data

``forecast``: re-forecast a kept model (config ``keep_models``) on a windows file::

    python -m medirl forecast --model results/train/eth_ucy/univ/benchmark/extended/seed0/model.pt \
        --windows resources/draws/eth_ucy/univ/benchmark/seed0.npz --out errors.csv

``lattice-floor``: how far the ground truth is from the lattice (the limit of any reward)::

    python -m medirl lattice-floor --windows resources/windows/eth_ucy/univ.npz --part val --variant extended

prints the mean over the windows of ``floor_ade``/``floor_fde`` (the best feasible lattice
path, :func:`medirl.lattice.lattice_floor`) and ``projection_ade``/``projection_fde``
(the greedy projection training learns, :func:`medirl.lattice.projection_errors`);
``--out`` writes them per window.

``--set KEY=VALUE`` (repeatable) forecasts with other forecast-only settings of the
variant (:class:`medirl.settings.PredictConfig`: ``cv_blend``, ``timing``, ``oversample`` ...),
so a candidate that differs from a kept model only there needs no training of its own::

    python -m medirl forecast --model .../extended/seed0/model.pt --windows .../seed0.npz --set cv_blend=0.25

A model whose variant has ``cv_blend: fit`` forecasts with the weight its record holds (fitted on
its run's validation windows, :mod:`medirl.blend`); ``--set cv_blend=0.25`` forecasts with another,
and the printed ``cv_blend`` is the weight used. A run whose deterministic forecast another entry's
network gave (``deterministic_from``, :mod:`medirl.choice`) forecasts with that kept network too, found
beside ``--model`` (``.../<entry>/seed<k>/model.pt``) at the weight its record holds, and prints its
entry as ``deterministic_from``; ``--set deterministic_from=[]`` forecasts with the run's own network alone.

``--windows`` is a cell's draw (the run's own test windows: the study's per-window
errors again) or a split's cache ``resources/windows/{dataset}/{split}.npz``;
``--metadata`` defaults to the ``model.json`` beside the model, ``--seed`` (the
sampled forecasts' generator) to the model's seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Sequence

import pandas as pd
import yaml

from .configuration import parse_config
from .data import DataFetchError, SplitData, fetch_dataset, load_datasets, load_split, resolve_mirror
from .data.splits import load_part
from .fileio import atomic_write
from .lattice import build_lattice, lattice_floor, projection_errors, window_geometry
from .layout import MODEL_JSON, MODEL_PT, WINDOWS_ROOT
from .metrics import SAMPLED_COLUMNS, forecast_errors, summarise
from .record import read_record
from .runtime import RuntimeConfig
from .scene import load_scene_maps
from .scoring import baseline_forecast, score_run
from .settings import BEST_OF_K, PredictConfig
from .study import ANCHOR, BASELINES
from .train import TrainedModel, chosen_network, load_checkpoint
from .variant import resolve_variant

DEFAULT_CONFIGS = ("config/config.yaml", "config/datasets.yaml")


def _read_config(path: str | None) -> tuple[dict, str]:
    """The config mapping holding ``datasets:`` (explicit path, else the first default that has one)."""
    candidates = [path] if path else [p for p in DEFAULT_CONFIGS if Path(p).is_file()]
    for p in candidates:
        try:
            with open(p, encoding="utf-8") as fh:
                cfg = yaml.safe_load(fh) or {}
        except OSError as exc:
            raise SystemExit(f"error: cannot read config {p}: {exc}") from exc
        if isinstance(cfg, dict) and "datasets" in cfg:
            return cfg, p
        if path:
            raise SystemExit(f"error: {p} has no 'datasets:' mapping")
    raise SystemExit(f"error: no config with a 'datasets:' mapping found (tried {', '.join(DEFAULT_CONFIGS)}); "
                     "pass --config")


def _dataset(args: argparse.Namespace):
    """The config and the entry of ``--dataset`` (an unknown name is an error naming the config file)."""
    cfg, cfg_path = _read_config(args.config)
    datasets = load_datasets(cfg["datasets"])
    if args.dataset not in datasets:
        raise SystemExit(f"error: dataset {args.dataset!r} not in {cfg_path} (have {sorted(datasets)})")
    return cfg, datasets[args.dataset]


def cmd_fetch(args: argparse.Namespace) -> int:
    cfg, ds = _dataset(args)
    mirror = resolve_mirror(args.data_mirror if args.data_mirror is not None else cfg.get("data_mirror"))
    checksums = fetch_dataset(ds, args.data_dir, mirror=mirror)
    print(f"{ds.name}: {len(checksums)} file(s) present and verified under {args.data_dir}")
    return 0


def cmd_baseline(args: argparse.Namespace) -> int:
    cfg, ds = _dataset(args)
    if args.split not in ds.splits:
        raise SystemExit(f"error: split {args.split!r} not defined for {args.dataset} (have {sorted(ds.splits)})")
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    mirror = resolve_mirror(args.data_mirror if args.data_mirror is not None else cfg.get("data_mirror"))
    fetch_dataset(ds, args.data_dir, mirror=mirror, log=log)
    baseline = BASELINES[args.method]
    sampled = baseline.sampled
    roles = ("train", "test") if sampled else ("test",)  # a sampled baseline is fitted on train
    if args.no_cache:  # only the files of those parts are needed, so read only those
        parts = {role: load_part(ds, args.split, role, args.data_dir, log=log) for role in roles}
    else:  # the whole split, cached for the workflow's later jobs
        split = load_split(ds, args.split, args.data_dir, cache_dir=args.cache_dir, log=log)
        parts = {role: getattr(split, role) for role in roles}
    test = parts["test"]
    # The study's sampler (config/config.yaml base), as rule baseline runs it; fitted on train only.
    forecast, fitted = baseline_forecast(baseline, parts.get("train"), test, _study_sampler().sampler, args.seed)
    if sampled:
        log(f"{args.method}: fitted on {len(parts['train'])} training windows: {fitted}")
    keys = ("n_windows", "ade", "fde", "nl_ade", "nl_fraction") + (SAMPLED_COLUMNS if sampled else ())
    summary = summarise(forecast_errors(forecast, test))
    result = {"dataset": args.dataset, "split": args.split, "method": args.method, **{k: summary[k] for k in keys}}
    result = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in result.items()}
    if args.json:
        print(json.dumps(result))
    else:
        best = (f", best-of-{BEST_OF_K} ADE {result['ade_best20']:.3f} m, FDE {result['fde_best20']:.3f} m"
                if sampled else "")
        print(f"{args.dataset}/{args.split} {args.method}: {result['n_windows']} test windows, "
              f"ADE {result['ade']:.3f} m, FDE {result['fde']:.3f} m, "
              f"NL-ADE {result['nl_ade'] if result['nl_ade'] is None else format(result['nl_ade'], '.3f')} m "
              f"({100 * result['nl_fraction']:.1f} % non-linear){best}")
    return 0


def _study_sampler():
    """The best-of-K sampler of the study (``n_samples``, ``draws``, ``reduction`` of config/config.yaml's
    ``base``; the code defaults where that file is absent), which rule baseline also uses."""
    path = Path(DEFAULT_CONFIGS[0])
    base = ((yaml.safe_load(path.read_text()) or {}).get("base") or {}) if path.is_file() else {}
    return resolve_variant(base, {}, where=f"{path}:base").predict


def cmd_forecast(args: argparse.Namespace) -> int:
    record_path = args.metadata or str(Path(args.model).with_name(MODEL_JSON))
    for path in (args.model, record_path, args.windows):
        if not Path(path).is_file():
            raise SystemExit(f"error: {path}: no such file")
    windows = getattr(SplitData.load(args.windows), args.part)
    seed = args.seed if args.seed is not None else read_record(record_path).run.seed
    device = RuntimeConfig(device=args.device).setup(threads=args.threads, seed=seed, where="--device")
    model = with_forecast_settings(load_checkpoint(args.model, record_path, device), args.set or [])
    scene_maps = _scene_maps(args, model.record.run.dataset) if "scene" in model.variant.features.channels else None
    deterministic = chosen_network(model.record, device, beside=args.model)
    score = score_run(model, windows, device, scene_maps=scene_maps, seed=seed, deterministic=deterministic)
    if args.out:
        score.write_errors(args.out)
    summary = summarise(score.errors)
    print(json.dumps({"model": args.model, "windows": args.windows, "part": args.part, "seed": seed,
                      "set": args.set or [], "cv_blend": model.record.forecast_variant.predict.cv_blend,
                      "deterministic_from": None if deterministic is None else deterministic.record.run.method,
                      **{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summary.items()}}))
    return 0


def with_forecast_settings(model: TrainedModel, assignments: Sequence[str]) -> TrainedModel:
    """``model`` forecasting with ``KEY=VALUE`` assignments (``--set``) to its forecast settings.

    Only :class:`~medirl.settings.PredictConfig` fields may change: they act after training
    (the network is the same whatever they are, ``tests/test_train.py``), so a candidate that
    differs from a kept model only in them is scored without training it again. A setting the
    network was trained with (lattice, features, model, train) is refused, naming it. Values are
    read as YAML scalars (``0.25``, ``median``, ``null``) and checked as the config's would be.
    As in the study, ``n_samples`` must be :data:`~medirl.settings.BEST_OF_K`, the K the
    ``*_best20`` columns are named for (the record's, or the one ``--set`` gives).
    """
    settings = {f.name for f in dataclasses.fields(PredictConfig)}
    changes: dict = {}
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        if not sep or not key:
            raise ValueError(f"--set {assignment!r}: expected KEY=VALUE")
        if key not in settings:
            raise ValueError(f"--set {key}: not a forecast setting (the network was trained with it); "
                             f"forecast settings: {sorted(settings)}")
        changes[key] = yaml.safe_load(text)
    if changes:
        predict = parse_config(PredictConfig, {**model.variant.to_dict()["predict"], **changes}, "--set")
        variant = dataclasses.replace(model.variant, predict=predict)
        record = dataclasses.replace(model.record, variant=variant)
        if "deterministic_from" in changes:
            if predict.deterministic_from:
                raise ValueError("--set deterministic_from: only [] (the run's own network gives the deterministic "
                                 "forecast); the choice among networks is made on the run's validation windows in "
                                 "its model job (medirl.choice)")
            record = dataclasses.replace(record, deterministic_choice=None)
        model = dataclasses.replace(model, record=record)
    n_samples = model.variant.predict.n_samples
    if n_samples != BEST_OF_K:
        where = "--set n_samples" if "n_samples" in changes else "the record's variant.predict.n_samples"
        raise ValueError(f"{where}: {n_samples}, but the best-of-K columns (ade_best20, fde_best20) are for "
                         f"K = {BEST_OF_K}, as in the study; forecast with n_samples={BEST_OF_K}")
    return model


def _scene_maps(args: argparse.Namespace, dataset: str):
    """The scene maps of ``dataset`` (the one the model was trained on) under ``--data-dir``."""
    cfg, cfg_path = _read_config(args.config)
    datasets = load_datasets(cfg["datasets"])
    if dataset not in datasets:
        raise SystemExit(f"error: the model was trained on {dataset!r}, which {cfg_path} does not define "
                         "(its scene maps feed the model's scene channels)")
    return load_scene_maps(datasets[dataset], args.data_dir)


def cmd_lattice_floor(args: argparse.Namespace) -> int:
    for path in (args.config, args.windows):
        if not Path(path).is_file():
            raise SystemExit(f"error: {path}: no such file")
    with open(args.config, encoding="utf-8") as fh:
        cfg = yaml.safe_load(fh) or {}
    ablations = cfg.get("ablations") or {}
    if args.variant not in ablations:
        raise SystemExit(f"error: {args.config}: no ablation {args.variant!r} (have {sorted(ablations)})")
    variant = resolve_variant(cfg.get("base") or {}, ablations[args.variant], where=f"ablations.{args.variant}")
    windows = getattr(SplitData.load(args.windows), args.part)
    lattice = build_lattice(variant.lattice)
    geometry = window_geometry(windows, variant.lattice)
    errors = pd.DataFrame({"window_id": windows.window_id})
    errors["floor_ade"], errors["floor_fde"] = lattice_floor(windows, lattice, geometry)
    errors["projection_ade"], errors["projection_fde"] = projection_errors(windows, lattice, geometry)
    if args.out:
        atomic_write(args.out, lambda tmp: errors.to_csv(tmp, index=False))
    print(json.dumps({"variant": args.variant, "windows": args.windows, "part": args.part, "n_windows": len(errors),
                      **{c: float(errors[c].mean()) for c in errors.columns[1:]}}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m medirl", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("baseline", help="score a baseline (cv, linear, cv_sampled, cvm_s) on a split's full test set")
    p.add_argument("--dataset", required=True, help="dataset entry name, e.g. eth_ucy, thor_magni")
    p.add_argument("--split", required=True, help="split name, e.g. eth, hotel, univ, zara1, zara2, scenario5")
    p.add_argument("--method", choices=sorted(BASELINES), default=ANCHOR,
                   help="baseline forecaster (a stochastic one also reports its best-of-K and KDE-NLL)")
    p.add_argument("--config", default=None,
                   help=f"YAML with a 'datasets:' mapping (default: first of {', '.join(DEFAULT_CONFIGS)})")
    p.add_argument("--data-dir", default="data", help="where dataset files are kept (default: data)")
    p.add_argument("--data-mirror", default=None,
                   help="local mirror folder to copy from (default: config data_mirror, else $MEDIRL_DATA_MIRROR)")
    p.add_argument("--cache-dir", default=WINDOWS_ROOT, help=f"window cache folder (default: {WINDOWS_ROOT})")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the window cache")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")
    p.add_argument("--seed", type=int, default=0, help="seed of a sampled baseline's draws (default: 0)")
    p.set_defaults(func=cmd_baseline)

    p = sub.add_parser("fetch", help="make a dataset's files present and verified (re-fetch only those that differ)")
    p.add_argument("--dataset", required=True, help="dataset entry name, e.g. eth_ucy, thor_magni")
    p.add_argument("--config", default=None,
                   help=f"YAML with a 'datasets:' mapping (default: first of {', '.join(DEFAULT_CONFIGS)})")
    p.add_argument("--data-dir", default="data", help="where dataset files are kept (default: data, as config data_dir)")
    p.add_argument("--data-mirror", default=None,
                   help="local mirror folder to copy from (default: config data_mirror, else $MEDIRL_DATA_MIRROR)")
    p.set_defaults(func=cmd_fetch)

    p = sub.add_parser("forecast", help=f"re-forecast a kept model ({MODEL_PT} + {MODEL_JSON}) on a windows file")
    p.add_argument("--model", required=True, help=f"the state dict, results/train/<run>/{MODEL_PT}")
    p.add_argument("--metadata", default=None, help=f"its run record {MODEL_JSON} (default: beside --model)")
    p.add_argument("--windows", required=True,
                   help="windows npz: a cell's draw resources/draws/<cell>.npz or a split resources/windows/<d>/<s>.npz")
    p.add_argument("--part", choices=("train", "val", "test"), default="test", help="which part to forecast")
    p.add_argument("--seed", type=int, default=None, help="sampling seed (default: the model's seed)")
    p.add_argument("--device", default="cpu", help="auto, cpu, cuda or cuda:N (default: cpu)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (default 1, as the workflow's jobs: the same numbers as the study)")
    p.add_argument("--out", default=None, help="write the per-window errors CSV here")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="change a forecast setting of the model's variant ("
                        f"{', '.join(f.name for f in dataclasses.fields(PredictConfig))}); repeatable")
    p.add_argument("--config", default=None,
                   help=f"YAML with a 'datasets:' mapping, for a model with scene channels (default: first of "
                        f"{', '.join(DEFAULT_CONFIGS)})")
    p.add_argument("--data-dir", default="data", help="where the scene maps were fetched (default: data)")
    p.set_defaults(func=cmd_forecast)

    p = sub.add_parser("lattice-floor",
                       help="the least ADE/FDE a variant's lattice can express on a windows file, and its projection's")
    p.add_argument("--windows", required=True, help="windows npz (a cell's draw or a split's cache)")
    p.add_argument("--part", choices=("train", "val", "test"), default="val", help="which part (default: val)")
    p.add_argument("--variant", default="extended", help="ablation entry of --config (default: extended)")
    p.add_argument("--config", default="config/config.yaml", help="YAML with base and ablations (default: config/config.yaml)")
    p.add_argument("--out", default=None, help="write the per-window floor and projection errors CSV here")
    p.set_defaults(func=cmd_lattice_floor)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (DataFetchError, ValueError) as exc:  # bad data or config: the message says what to fix
        print(f"error: {exc}", file=sys.stderr)
        return 2
