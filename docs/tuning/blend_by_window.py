"""Validation round: does a blend weight that depends on what the window shows beat one weight per run?

Rule (written before the run): a window-dependent blend is built only if, cross-fitted on the
validation windows (fit on one half, scored on the other, both ways), it has a lower mean ADE than
the one-weight fit (``cv_blend: fit``, :mod:`medirl.blend`) on the five ETH/UCY splits' mean **and**
on their decelerating windows (:mod:`medirl.conditions`' speed change below -0.2 m/s).

Candidates: a weight per bin of the observed speed change (last observed step's speed minus the mean
of the first three, bins at ±0.2 m/s), of the crowd density (neighbours within 2 m: 0, 1–2, 3+), of
the observed speed (0.5, 1.0, 1.5 m/s), and of speed change × density; a bin of fewer than 30
fitting windows takes the half's one weight.

Second round, the same rule, written before its run: a weight per bin of what the model's own
forecast says, known before the future like the others — its **reach**, the unblended forecast's
displacement at the last step over constant velocity's (bins at 0.85 and 1.0: the policy slows
down, keeps to CV's pace within 15 %, goes farther), and its **spread**, the mean distance of the
first K raw draws' end points from their mean over constant velocity's displacement (tertiles
of the fitting half); and reach × spread (3 × 3 bins).

Reads a study's kept ``extended`` models of the benchmark subset, seed 0, and their window files
(the validation windows only); no test window is read. Usage::

    python docs/tuning/blend_by_window.py --study STUDY_DIR --data-dir ../shared/data
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import torch

from medirl.baselines import constant_velocity
from medirl.blend import GRID
from medirl.conditions import CHANGE_THRESHOLD, window_conditions
from medirl.data import SplitData
from medirl.metrics import ade
from medirl.predict import forecast
from medirl.settings import HORIZON
from medirl.study import Study
from medirl.train import load_checkpoint

SPLITS = [("eth_ucy", s) for s in ("eth", "hotel", "univ", "zara1", "zara2")] + [("thor_magni", "scenario5")]
MIN_BIN = 30


def observed(val, conditions) -> dict[str, np.ndarray]:
    """What the window shows (the candidates' bin keys): observed speed change, density (of its
    :func:`~medirl.conditions.window_conditions` ``conditions``) and speed."""
    speed = np.linalg.norm(np.diff(val.obs[..., :2], axis=1), axis=-1) / val.dt
    return {"speed_change": np.digitize(speed[:, -1] - speed[:, :3].mean(axis=1), [-0.2, 0.2]),
            "density": np.digitize(conditions["density"].to_numpy(), [1, 3]),
            "speed": np.digitize(speed[:, -1], [0.5, 1.0, 1.5])}


def forecast_says(policy: np.ndarray, raw: np.ndarray, cv: np.ndarray) -> dict[str, np.ndarray]:
    """What the unblended forecast says (the second round's bin keys, module docstring): its reach
    against constant velocity's and the spread of its raw draws' end points, both over CV's reach
    (the windows' own scale)."""
    origin = cv[:, 0] - (cv[:, 1] - cv[:, 0])  # the last observed point: CV moves one step per sample
    cv_reach = np.maximum(np.linalg.norm(cv[:, -1] - origin, axis=-1), 1e-6)
    reach = np.linalg.norm(policy[:, -1] - origin, axis=-1) / cv_reach
    ends = raw[:, :, -1]
    spread = np.linalg.norm(ends - ends.mean(axis=1, keepdims=True), axis=-1).mean(axis=1) / cv_reach
    return {"reach": np.digitize(reach, [0.85, 1.0]), "spread": spread}


def tertiles(values: np.ndarray) -> np.ndarray:
    """Bins 0, 1, 2 of ``values`` at the tertiles of each half's fitting windows, the halves of
    :func:`cross_fitted` (so that no window's bin is set by its own value's rank among the scored)."""
    n = len(values)
    first = np.arange(n) < n // 2
    bins = np.empty(n, dtype=int)
    for fit, score in ((first, ~first), (~first, first)):
        bins[score] = np.digitize(values[score], np.quantile(values[fit], [1 / 3, 2 / 3]))
    return bins


def cross_fitted(ades: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Per-window ADE of the weight fitted per bin on the other half of the windows."""
    n = len(ades)
    first = np.arange(n) < n // 2
    err = np.empty(n)
    for fit, score in ((first, ~first), (~first, first)):
        one = int(np.argmin(ades[fit].mean(axis=0)))
        choice = {b: (int(np.argmin(ades[fit & (bins == b)].mean(axis=0)))
                      if (fit & (bins == b)).sum() >= MIN_BIN else one) for b in np.unique(bins)}
        idx = np.array([choice[b] for b in bins[score]])
        err[score] = ades[score][np.arange(score.sum()), idx]
    return err


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", required=True, help="a study folder with kept benchmark models (seed 0)")
    parser.add_argument("--config", default="config/config.yaml")
    parser.add_argument("--data-dir", default="../shared/data")
    args = parser.parse_args()
    torch.set_num_threads(1)
    import yaml
    config = {**yaml.safe_load(open(Path(args.config).parent / "datasets.yaml")), **yaml.safe_load(open(args.config))}
    study = Study.from_config(config)
    from medirl.scene import load_scene_maps
    totals: dict[str, list[tuple[float, float]]] = {}
    for dataset, split in SPLITS:
        run = Path(args.study) / f"results/train/{dataset}/{split}/benchmark/extended/seed0"
        model = load_checkpoint(run / "model.pt", run / "model.json", torch.device("cpu"))
        val = SplitData.load(Path(args.study) / f"resources/draws/{dataset}/{split}/benchmark/seed0.npz").val
        unblended = dataclasses.replace(model.variant, predict=dataclasses.replace(model.variant.predict, cv_blend=0.0))
        unblended_forecast = forecast(model.net, unblended, model.lattice, val, model.record.run.seed,
                                      torch.device("cpu"), scene_maps=load_scene_maps(study.datasets[dataset], args.data_dir))
        policy = unblended_forecast.mean
        cv = constant_velocity(val.obs, HORIZON)
        ades = np.stack([ade((1 - w) * policy + w * cv, val.fut) for w in GRID], axis=1)  # (windows, weights)
        conditions = window_conditions(val)
        decel = conditions["speed_change"].to_numpy() < -CHANGE_THRESHOLD
        keys = observed(val, conditions)
        says = forecast_says(policy, unblended_forecast.raw_samples, cv)
        spread = tertiles(says["spread"])
        candidates = {"one weight": np.zeros(len(val), dtype=int), **keys,
                      "speed_change x density": keys["speed_change"] * 3 + keys["density"],
                      "reach": says["reach"], "spread": spread, "reach x spread": says["reach"] * 3 + spread}
        cells = []
        for name, bins in candidates.items():
            err = cross_fitted(ades, bins)
            if dataset == "eth_ucy":
                totals.setdefault(name, []).append((err.mean(), err[decel].mean()))
            cells.append(f"{name} {err.mean():.4f} / {err[decel].mean():.4f}")
        print(f"{split} ({len(val)} windows, {decel.sum()} decelerating): " + "; ".join(cells), flush=True)
    for name, values in totals.items():
        mean_all, mean_decel = np.mean(values, axis=0)
        print(f"ETH/UCY 5-split mean, {name}: all {mean_all:.4f}, decelerating {mean_decel:.4f}")


if __name__ == "__main__":
    main()
