"""Job script of rule model: train one variant on each seed's cell, then score it there.

One job per (dataset, split, subset, variant) (:class:`medirl.study.ModelJob`); its
seeds run one after the other in this process, so torch starts once per job and each
trained model (with the lattice it was trained on) goes straight to the forecast without
a checkpoint on disk. Per seed: :func:`medirl.train.train_variant` on the cell's
train/val windows (or, for an entry that changes only forecast settings, the network its parent's
job trained and kept, :func:`medirl.train.trained_run` and :meth:`medirl.study.Study.trained_by`), :func:`medirl.scoring.fit_forecast_settings` on its validation windows
(``cv_blend: fit``: the blend weight, recorded in the run's ``model.json``) and, with
``deterministic_from``, :func:`medirl.scoring.choose_deterministic` among the networks those entries' jobs
kept in the cell (:mod:`medirl.choice`), then
:func:`medirl.scoring.score_run` on its test windows, which are
the very windows the baselines of the cell are scored on (rule draw), so every
comparison is paired. Each
run is seeded again (:func:`medirl.runtime.seed_everything`), and training and
forecasting draw from generators seeded by the run's seed, so a run's numbers do
not depend on which other seeds share its job.

Writes, per run (:class:`medirl.study.RunKey` paths, inside the job's two output
folders): the per-window errors, and with :func:`medirl.train.save_run` the per-epoch
losses and the run record (:class:`medirl.record.RunRecord`: the variant as run on these
data, feature channels, run identity, and the run's timings ``epoch_seconds``,
``train_seconds`` and ``forecast_seconds``, read by ``python -m medirl.bench overhead``);
the runs config ``keep_models`` names (``params.keep``) also write the state dict, which
``python -m medirl forecast`` re-forecasts.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/model.py``.
"""

import dataclasses
from pathlib import Path

from _helpers import job_device, job_logging, mock_snakemake
from medirl.data.windows import SplitData, file_identity
from medirl.runtime import seed_everything
from medirl.scene import load_scene_maps
from medirl.scoring import choose_deterministic, fit_forecast_settings, score_run
from medirl.study import ModelJob, Study
from medirl.train import candidate_networks, save_run, train_variant, trained_run
from medirl.variant import resolve_variant

if "snakemake" not in globals():
    snakemake = mock_snakemake("model", dataset="thor_magni", split="scenario5", subset="seed_scale", variant="original")

with job_logging(snakemake):
    job = ModelJob(**{k: snakemake.wildcards[k] for k in ("dataset", "split", "subset", "variant")})
    seeds, keep = list(snakemake.params.seeds), set(snakemake.params.keep)
    trained_by = dataclasses.replace(job, variant=snakemake.params.trained_by) if snakemake.params.trained_by else None
    device = job_device(snakemake, seed=seeds[0])
    # params.settings is the variant's merged flat settings (base + overrides); the
    # height z is used where the data has it (the 3-D state becomes 2-D without z).
    resolved = resolve_variant(snakemake.params.settings, {}, where=f"ablations.{job.variant}")
    scene_maps = None
    if "scene" in resolved.features.channels:
        scene_maps = load_scene_maps(Study.dataset_config(snakemake.config, job.dataset), snakemake.config["data_dir"])
        if scene_maps is None:
            print(f"{job.dataset} has no scene_context: the scene channels are 'unknown' for every window")
    Path(snakemake.output.errors).mkdir(parents=True, exist_ok=True)
    for seed, draw in zip(seeds, snakemake.input.draws, strict=True):
        run = job.run(seed)
        seed_everything(seed)
        data = SplitData.load(draw, identity=file_identity(run.cell()))
        variant = resolved.for_data(data.train.has_z)
        print(f"{run.path()}: {len(data.train)} train, {len(data.val)} val, {len(data.test)} test windows on {device}")
        if trained_by is None:
            result = train_variant(data.train, data.val, variant, run, device, progress=print, scene_maps=scene_maps)
        else:  # an entry that changes only forecast settings: the network its parent's job trained on this cell
            source = trained_by.run(seed)
            result = trained_run(source, variant, run, device)
            print(f"{run.path()}: forecasts with the network of {source.path()} (trained there)")
        # cv_blend: fit: the weight fitted on this run's validation windows, before any test window.
        result = dataclasses.replace(result, model=fit_forecast_settings(result.model, data.val, device, scene_maps))
        fit = result.model.record.cv_blend_fit
        if fit is not None:
            print(f"{run.path()}: cv_blend fitted on {fit.n_val} validation windows in {fit.seconds:.1f} s: "
                  f"w = {fit.weight:g} (validation ADE {min(fit.val_ade):.3f} m; at w = 0 {fit.val_ade[0]:.3f} m)")
        # deterministic_from: the network of the deterministic forecast chosen on the validation windows too.
        candidates = candidate_networks(run, variant, device)
        result = dataclasses.replace(result, model=choose_deterministic(result.model, candidates, data.val, device,
                                                                        scene_maps))
        choice = result.model.record.deterministic_choice
        if choice is not None:
            ades = ", ".join(f"{name} {ade:.4f} m (w = {w:g})"
                             for name, ade, w in zip(choice.candidates, choice.val_ade, choice.weights))
            print(f"{run.path()}: deterministic forecast chosen on {choice.n_val} validation windows: "
                  f"{choice.chosen} ({ades})")
        deterministic = next((c for c in candidates if choice is not None and choice.chose_other
                              and c.record.run.method == choice.chosen), None)
        score = score_run(result.model, data.test, device, scene_maps=scene_maps, deterministic=deterministic)
        score.write_errors(run.eval_csv())
        save_run(result, run.train_dir(), keep_weights=seed in keep, n_test=len(data.test),
                 forecast_seconds=score.seconds)
        errors = score.errors
        print(f"{run.path()}: {len(errors)} windows in {score.seconds:.1f} s: ADE {errors['ade'].mean():.3f} m, "
              f"FDE {errors['fde'].mean():.3f} m, best-of-{variant.predict.n_samples} ADE "
              f"{errors['ade_best20'].mean():.3f} m, accuracy {errors['accuracy'].mean():.3f}")
