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

or, closer in time, each tree in a worker process of its own that loads once and forecasts on
request, the two alternating run by run (``pair``; prints every run's windows/s and the ratios)::

    python docs/bench/forecast_against_tree.py pair ../medirl-10710fe . STUDY 20

``STUDY`` is a study folder with the benchmark subset's kept univ ``extended`` model (seed 0) and
its window file; a fourth argument names the data folder of the scene maps (default
``../shared/data``). The network is rebuilt from the tree's own ``config/config.yaml`` variant (the
same settings at both commits) with the kept weights and the run's fitted blend weight, so that a
tree older than the run record's format still loads it. Prints the best of ``REPEATS`` runs of the
forecast and its per-window errors of the first 500 test windows, at one thread, with the memory
allocation the tree's model jobs use (``footprint.reuse_freed_memory`` where the tree has it).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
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


def load(tree: str, study_dir: str, data_dir: str):
    """The tree's forecast of the kept model's first 500 univ test windows, as a function that runs it
    once (with its per-window errors) and returns the seconds it took."""
    torch.set_num_threads(1)
    try:  # the tree's model jobs keep freed memory for reuse (medirl.runtime.RuntimeConfig.setup) where it has this
        from medirl.footprint import reuse_freed_memory
    except ImportError:
        pass
    else:
        reuse_freed_memory()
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

    def run_once() -> float:
        started = time.perf_counter()
        forecast_errors(forecast(net, variant, lattice, test, 0, torch.device("cpu"), scene_maps=scene_maps), test)
        return time.perf_counter() - started

    return run_once, len(test)


def main(tree: str, study_dir: str, repeats: int, data_dir: str) -> None:
    run_once, n_windows = load(tree, study_dir, data_dir)
    best = min(run_once() for _ in range(repeats))
    print(f"{tree}: best of {repeats} {best:.3f} s, {n_windows / best:.1f} windows/s")


def serve(tree: str, study_dir: str, data_dir: str) -> None:
    """A worker of :func:`pair`: loads once, then runs the forecast once per line read, printing its seconds."""
    run_once, _ = load(tree, study_dir, data_dir)
    run_once()  # warm-up
    print("ready", flush=True)
    for _ in sys.stdin:
        print(f"{run_once():.6f}", flush=True)


def pair(old_tree: str, new_tree: str, study_dir: str, rounds: int, data_dir: str) -> None:
    """Both trees' forecasts, each in its own worker process, run one after the other ``rounds``
    times (the order swapped every round), so that each ratio's two runs see the machine alike."""
    workers = {}
    for tree in (old_tree, new_tree):
        env = {**os.environ, "PYTHONPATH": str(Path(tree) / "src")}
        workers[tree] = subprocess.Popen([sys.executable, __file__, "serve", tree, study_dir, data_dir], env=env,
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for worker in workers.values():
        if worker.stdout.readline().strip() != "ready":
            raise RuntimeError("a worker did not start")
    seconds = {tree: [] for tree in workers}
    for index in range(rounds):
        for tree in ((old_tree, new_tree) if index % 2 == 0 else (new_tree, old_tree)):
            workers[tree].stdin.write("run\n")
            workers[tree].stdin.flush()
            seconds[tree].append(float(workers[tree].stdout.readline()))
    for worker in workers.values():
        worker.stdin.close()
        worker.wait()
    ratios = [old / new for old, new in zip(seconds[old_tree], seconds[new_tree])]
    print(f"{old_tree}: {' '.join(f'{500 / s:.1f}' for s in seconds[old_tree])} windows/s")
    print(f"{new_tree}: {' '.join(f'{500 / s:.1f}' for s in seconds[new_tree])} windows/s")
    print(f"ratios {' '.join(f'{r:.2f}' for r in ratios)}; median {float(np.median(ratios)):.2f}x, "
          f"at least 4x in {sum(r >= 4 for r in ratios)} of {len(ratios)}")


if __name__ == "__main__":
    if sys.argv[1] == "serve":
        serve(sys.argv[2], sys.argv[3], sys.argv[4])
    elif sys.argv[1] == "pair":
        pair(sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]), sys.argv[6] if len(sys.argv) > 6 else "../shared/data")
    else:
        main(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] if len(sys.argv) > 4 else "../shared/data")
