"""Times the forecast of one package tree on a kept model's windows, for comparing two commits.

``python -m medirl.bench forecast`` times the forecast beside its plain reference
(:mod:`medirl.predict_reference`), which shares the features, soft value iteration and KDE kernel
with the fast path, so its ratio counts the forecast's own changes only. This script times a whole
tree's forecast instead: run it with each tree's ``src`` on ``PYTHONPATH``, alternating, on the
same windows and weights::

    git worktree add --detach ../medirl-10710fe 10710fe
    for round in 1 2 3; do
      PYTHONPATH=../medirl-10710fe/src python docs/bench/forecast_against_tree.py ../medirl-10710fe STUDY 3
      PYTHONPATH=src python docs/bench/forecast_against_tree.py . STUDY 3
    done

``STUDY`` is a study folder with the benchmark subset's kept univ ``extended`` model (seed 0) and
its window file; a fourth argument names the data folder of the scene maps (default
``../shared/data``). The network is rebuilt from the tree's own ``config/config.yaml`` variant (the
same settings at both commits) with the kept weights and the run's fitted blend weight, so that a
tree older than the run record's format still loads it. Prints the best of ``REPEATS`` runs of the
forecast and its per-window errors of the first 500 test windows, at one thread.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from medirl.data import SplitData
from medirl.features import channel_names
from medirl.lattice import build_lattice
from medirl.metrics import forecast_errors
from medirl.predict import forecast
from medirl.scene import load_scene_maps
from medirl.study import Study

try:  # where the tree keeps it
    from medirl.model import build_model
except ImportError:
    from medirl.train import build_model


def main(tree: str, study_dir: str, repeats: int, data_dir: str) -> None:
    torch.set_num_threads(1)
    config_dir = Path(tree) / "config"
    config = {**yaml.safe_load(open(config_dir / "datasets.yaml")), **yaml.safe_load(open(config_dir / "config.yaml"))}
    study = Study.from_config(config)
    run = Path(study_dir) / "results/train/eth_ucy/univ/benchmark/extended/seed0"
    test = SplitData.load(Path(study_dir) / "resources/draws/eth_ucy/univ/benchmark/seed0.npz").test.take(np.arange(500))
    weight = json.loads((run / "model.json").read_text())["cv_blend_fit"]["weight"]
    variant = study.variants["extended"].for_data(test.has_z)
    variant = dataclasses.replace(variant, predict=dataclasses.replace(variant.predict, cv_blend=weight))
    lattice = build_lattice(variant.lattice)
    net = build_model(variant, len(channel_names(variant.features)), lattice, seed=0).eval()
    net.load_state_dict(torch.load(run / "model.pt", weights_only=True))
    scene_maps = load_scene_maps(study.datasets["eth_ucy"], data_dir)
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        forecast_errors(forecast(net, variant, lattice, test, 0, torch.device("cpu"), scene_maps=scene_maps), test)
        best = min(best, time.perf_counter() - started)
    print(f"{tree}: best of {repeats} {best:.3f} s, {len(test) / best:.1f} windows/s")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] if len(sys.argv) > 4 else "../shared/data")
