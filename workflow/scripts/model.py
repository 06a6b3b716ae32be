"""Job script of rules model and model_kept: train one variant on its cell's windows, then score it.

One job per run (dataset, split, subset, variant, seed), so torch starts once and
the trained network goes straight to the forecast without a checkpoint on disk:
:func:`medirl.train.train_variant` on the cell's train/val windows, then
:func:`medirl.predict.forecast` on its test windows, which are the very windows
the baselines of the cell are scored on (rule draw), so every comparison is paired.

Writes the per-window errors, the per-epoch losses (losses.csv) and the metadata
(model.json: the variant as run on these data, feature channels, seed, run
identity, and the job's timings ``epoch_seconds``, ``train_seconds`` and
``forecast_seconds``, read by ``python -m medirl.bench overhead``); rule
model_kept (the runs config ``keep_models`` names) also writes the state dict
(model.pt), which ``python -m medirl forecast`` re-forecasts.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/model.py``.
"""

import time

import pandas as pd

from _helpers import job_device, job_logging, mock_snakemake
from medirl.data.windows import SplitData
from medirl.metrics import forecast_errors
from medirl.predict import forecast
from medirl.scene import load_scene_maps
from medirl.study import Study
from medirl.train import restore_network, save_checkpoint, train_variant
from medirl.variant import resolve_variant

if "snakemake" not in globals():
    snakemake = mock_snakemake(
        "model", dataset="thor_magni", split="scenario5", subset="seed_scale", variant="original", seed="0"
    )

with job_logging(snakemake):
    w = snakemake.wildcards
    seed = int(w.seed)
    device = job_device(snakemake)
    data = SplitData.load(snakemake.input.draw)
    # params.settings is the variant's merged flat settings (base + overrides); the
    # height z is used where the data has it (the 3-D state becomes 2-D without z).
    variant = resolve_variant(snakemake.params.settings, {}, where=f"ablations.{w.variant}")
    variant = variant.for_data(data.train.has_z)
    print(f"{w.dataset}/{w.split}/{w.subset}/{w.variant}/seed{seed}: {len(data.train)} train, "
          f"{len(data.val)} val, {len(data.test)} test windows on {device}")

    scene_maps = None
    if "scene" in variant.features.channels:
        scene_maps = load_scene_maps(Study.dataset_config(snakemake.config, w.dataset), snakemake.config["data_dir"])
        if scene_maps is None:
            print(f"{w.dataset} has no scene_context: the scene channels are 'unknown' for every window")
    result = train_variant(data.train, data.val, variant, seed, device, progress=print, scene_maps=scene_maps)
    net = restore_network(variant, result.metadata, result.state_dict, device)
    started = time.perf_counter()
    errors = forecast_errors(forecast(net, variant, data.test, seed, device, scene_maps=scene_maps), data.test)
    forecast_seconds = time.perf_counter() - started

    errors.to_csv(snakemake.output.errors, index=False)
    pd.DataFrame(result.history, columns=["epoch", "train_loss", "val_loss"]).to_csv(
        snakemake.output.losses, index=False
    )
    result.metadata.update(dataset=w.dataset, split=w.split, subset=w.subset, variant_name=w.variant,
                           n_test=len(data.test), forecast_seconds=forecast_seconds)
    save_checkpoint(result, snakemake.output.get("model"), snakemake.output.metadata)
    print(f"{len(errors)} windows in {forecast_seconds:.1f} s: ADE {errors['ade'].mean():.3f} m, "
          f"FDE {errors['fde'].mean():.3f} m, best-of-{variant.predict.n_samples} ADE "
          f"{errors['ade_best20'].mean():.3f} m, accuracy {errors['accuracy'].mean():.3f}")
