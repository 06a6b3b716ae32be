"""A validation-only analysis (a record, run by hand; no test runs it): would the constant-velocity blend
weight, fitted per run, do better out of sample if it depended on what the window shows?

Run in a finished benchmark study folder whose ``extended`` models are kept for every seed
(``config/benchmark.yaml``):

    python docs/tuning/blend_by_window.py .            # from the study folder, with the package installed

For each kept ``extended`` run of the benchmark subset it forecasts the run's validation windows with
its own settings and no blend (as ``cv_blend: fit`` does, :mod:`medirl.blend`), and scores, out of fold
(two folds: the first and the second half of the validation windows, each fitted on the other), the
single weight of the grid (the rule of :mod:`medirl.blend`) against a weight per tercile (terciles of the
fitting fold) of one window property: the observed speed (last step / 0.4 s), the speed change over the
observation (last step's speed minus the second's), and the model's own spread (the mean distance of its
first 20 rollouts' endpoints from their mean). No test window is read.
"""

import dataclasses
import glob
import json
import sys

import numpy as np
import pandas as pd
import torch
import yaml

from medirl.baselines import constant_velocity
from medirl.blend import GRID
from medirl.data.windows import SplitData
from medirl.predict import forecast
from medirl.scene import load_scene_maps
from medirl.study import Study
from medirl.train import load_checkpoint

DT = 0.4


def out_of_fold(err: np.ndarray, feature: np.ndarray | None) -> float:
    """Mean out-of-fold ADE of the grid weights chosen on the other fold (per tercile of ``feature``)."""
    n = len(err)
    half = n // 2
    total = 0.0
    for fit, ev in ((np.arange(half), np.arange(half, n)), (np.arange(half, n), np.arange(half))):
        if feature is None:
            total += err[ev, int(np.argmin(err[fit].mean(axis=0)))].sum()
            continue
        edges = np.quantile(feature[fit], [1 / 3, 2 / 3])
        bins_fit, bins_ev = np.digitize(feature[fit], edges), np.digitize(feature[ev], edges)
        for b in range(3):
            j = int(np.argmin(err[fit][bins_fit == b].mean(axis=0))) if (bins_fit == b).any() else 0
            total += err[ev][bins_ev == b, j].sum()
    return total / n


def main(root: str) -> None:
    config = yaml.safe_load(open(f"{root}/config/datasets.yaml"))
    config.update(yaml.safe_load(open(f"{root}/config/config.yaml")))
    grid = np.array(GRID)
    rows = []
    for pt in sorted(glob.glob(f"{root}/results/train/*/*/benchmark/extended/seed*/model.pt")):
        dataset, split, seed = pt.split("/")[-6], pt.split("/")[-5], int(pt.split("/")[-2][len("seed"):])
        model = load_checkpoint(pt, pt.replace("model.pt", "model.json"), torch.device("cpu"))
        scene_maps = (load_scene_maps(Study.dataset_config(config, dataset), f"{root}/data")
                      if "scene" in model.variant.features.channels else None)
        val = SplitData.load(f"{root}/resources/draws/{dataset}/{split}/benchmark/seed{seed}.npz").val
        unblended = dataclasses.replace(model.variant, predict=dataclasses.replace(
            model.variant.predict, cv_blend=0.0, reduction="none"))
        fc = forecast(model.net, unblended, model.lattice, val, seed, torch.device("cpu"), scene_maps=scene_maps)
        cv, truth = constant_velocity(val.obs, 12), val.fut[..., :2]
        err = np.stack([np.linalg.norm((1 - w) * fc.mean + w * cv - truth, axis=-1).mean(axis=1) for w in grid], axis=1)
        speed = np.linalg.norm(val.obs[:, -1, :2] - val.obs[:, -2, :2], axis=-1) / DT
        speed_change = speed - np.linalg.norm(val.obs[:, 2, :2] - val.obs[:, 1, :2], axis=-1) / DT
        ends = fc.raw_samples[:, :, -1]
        spread = np.linalg.norm(ends - ends.mean(axis=1, keepdims=True), axis=-1).mean(axis=1)
        single = out_of_fold(err, None)
        row = {"dataset": dataset, "split": split, "seed": seed, "n_val": len(val), "single": single}
        for name, feature in (("speed", speed), ("speed_change", speed_change), ("spread", spread)):
            row[f"d_{name}"] = out_of_fold(err, feature) - single
        rows.append(row)
        print(json.dumps(row), flush=True)
    table = pd.DataFrame(rows)
    print(table.groupby(["dataset", "split"])[["single", "d_speed", "d_speed_change", "d_spread"]].mean().round(4)
          .to_string())


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else ".")
