"""Scoring: a trained model's run (:func:`score_run`), and a baseline entry's forecasts in the form of a model's.

:func:`score_run` is the one forecast-then-errors sequence of a trained model
(:class:`medirl.train.TrainedModel`, on the lattice it was trained with): the model job
scores its run with it, ``python -m medirl forecast`` re-scores a kept model, the scene
figures draw its forecasts. It forecasts with the record's
:attr:`~medirl.record.RunRecord.forecast_variant`: a weight that :func:`fit_forecast_settings`
fitted on the run's validation windows (``cv_blend: fit``, :mod:`medirl.blend`) in place of ``fit``.

:func:`baseline_forecast` gives a baseline entry's forecasts of a cell's test windows as a
model's (:class:`medirl.predict.Forecast`).
A deterministic kind gives its forecast alone. A stochastic kind draws
``max(draws, kde_samples)`` trajectories per window once (the study's shared sampler,
:attr:`medirl.study.Study.sampler`), like :func:`medirl.predict.forecast`: the first
``draws`` are reduced to K (the kind's own reduction, e.g. ``none`` for CVM-S, else the
shared one, :func:`medirl.sampling.reduce_straight_lines`), the first K are also kept as drawn
(``raw_samples``), and the first ``kde_samples`` give the KDE-NLL of the truth
(:func:`medirl.kde.kde_nll_of_lines`). Each draw is a straight line (a constant displacement per
step, :attr:`medirl.baselines.BaselineKind.draws`), so only the displacements are held, not the
trajectories. Windows go in chunks of :data:`CHUNK`, chunk ``i`` drawing from the generator seeded
``(seed, i)``.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from medirl.baselines import BaselineSpec, constant_velocity, straight_lines
from medirl.blend import blend_ades, fit_blend
from medirl.choice import DeterministicChoice, choose
from medirl.data.windows import Windows
from medirl.fileio import atomic_write
from medirl.footprint import release_freed_memory
from medirl.forecasts import Forecast
from medirl.metrics import forecast_errors
from medirl.settings import FIT, HORIZON

if TYPE_CHECKING:  # annotations only: a deterministic baseline's job scores without importing torch
    import torch

    from medirl.scene import SceneMaps
    from medirl.train import TrainedModel

__all__ = ["RunScore", "score_run", "fit_forecast_settings", "choose_deterministic", "baseline_forecast"]

CHUNK = 512
"""Test windows drawn, reduced and scored together."""


@dataclass(frozen=True)
class RunScore:
    """What :func:`score_run` returns."""

    forecast: Forecast
    """The model's forecasts of the windows."""
    errors: pd.DataFrame
    """Per-window errors (:func:`medirl.metrics.forecast_errors`): the run's eval file."""
    seconds: float
    """Wall seconds of the forecast and the errors (the record's ``forecast_seconds``)."""

    def write_errors(self, path: str | os.PathLike) -> None:
        """Write :attr:`errors` as a per-window error CSV (atomically)."""
        atomic_write(path, lambda tmp: self.errors.to_csv(tmp, index=False))


def score_run(model: TrainedModel, windows: Windows, device: "torch.device", scene_maps: "SceneMaps | None" = None,
              seed: int | None = None, deterministic: TrainedModel | None = None) -> RunScore:
    """Forecast ``windows`` with ``model`` (on its own lattice) and score every window.

    ``seed`` seeds the sampled forecasts' generator; None takes the run's seed, as its model
    job scored it (so a kept model re-scores its own test windows to the same errors).
    ``scene_maps`` (:func:`medirl.scene.load_scene_maps`) feeds the ``scene`` channels.
    ``deterministic``: the network the record's :attr:`~medirl.record.RunRecord.deterministic_choice` chose,
    where that is another entry's (:func:`medirl.train.chosen_network`): it gives the deterministic forecast,
    at the weight the choice recorded, and the deterministic member of a K-means set (:mod:`medirl.choice`);
    None where the run's own network gives it. A network given where the record chose none, or not the
    chosen entry's, is a ValueError naming the run.
    """
    from medirl.predict import forecast  # torch: imported by the model's scoring only (module docstring)

    started = time.perf_counter()
    seed = model.record.run.seed if seed is None else seed
    choice = model.record.deterministic_choice
    other = choice.chosen if choice is not None and choice.chose_other else None
    given = None if deterministic is None else deterministic.record.run.method
    if given != other:
        raise ValueError(f"{model.record.run.path()}: its record chose {other or 'its own network'} for the "
                         f"deterministic forecast, but {given or 'its own network'} was given to forecast with")
    variant = model.record.forecast_variant
    fc = forecast(model.net, variant, model.lattice, windows, seed, device, scene_maps=scene_maps)
    if deterministic is not None:
        chosen = _deterministic_only(deterministic.variant, choice.weight)
        mean = forecast(deterministic.net, chosen, deterministic.lattice, windows, seed, device,
                        scene_maps=scene_maps).mean
        samples = fc.samples
        if variant.predict.reduction != "none":  # the K-means set's first member is the deterministic forecast
            samples = samples.copy()
            samples[:, 0] = mean
        fc = dataclasses.replace(fc, mean=mean, samples=samples)
    errors = forecast_errors(fc, windows)
    return RunScore(forecast=fc, errors=errors, seconds=time.perf_counter() - started)


def fit_forecast_settings(model: TrainedModel, windows: Windows, device: "torch.device",
                          scene_maps: "SceneMaps | None" = None) -> TrainedModel:
    """``model`` with the forecast settings its variant fits on validation windows fitted on ``windows``
    (the run's validation windows) and recorded in its record; a variant that fits none is returned as it is.

    ``cv_blend: fit`` (:mod:`medirl.blend`): one forecast of ``windows`` with the variant's own settings
    but no blend (``cv_blend = 0``) and no K-means of its draws, seeded by the run's seed, and the weight of the grid with the
    lowest validation ADE, stored as :attr:`medirl.record.RunRecord.cv_blend_fit`, which :func:`score_run`
    then forecasts with. No test window is involved; the network is unchanged.
    """
    if not model.variant.predict.fits_cv_blend:
        return model
    if len(windows) == 0:
        raise ValueError(f"{model.record.run.path()}: cv_blend is 'fit' but the run has no validation windows "
                         "to fit it on")
    started = time.perf_counter()
    policy = _unblended_forecast(model, windows, device, scene_maps)
    fit = fit_blend(policy, windows.obs, windows.fut, seconds=time.perf_counter() - started)
    return dataclasses.replace(model, record=dataclasses.replace(model.record, cv_blend_fit=fit))


def _deterministic_only(variant, weight: float):
    """``variant`` forecasting with the constant-velocity weight ``weight``, for its deterministic forecast alone:
    without the K-means of its draws (``reduction: none``), which the deterministic forecast does not read
    (:func:`medirl.predict.forecast` draws the same rollouts and takes the same median either way)."""
    return dataclasses.replace(variant, predict=dataclasses.replace(variant.predict, cv_blend=weight, reduction="none"))


def _unblended_forecast(model: TrainedModel, windows: Windows, device: "torch.device",
                        scene_maps: "SceneMaps | None") -> np.ndarray:
    """``model``'s deterministic forecast of ``windows`` without the blend (``cv_blend = 0``), seeded by its run's
    seed: what a blend fit reads (:func:`medirl.blend.fit_blend`, :func:`medirl.blend.blend_ades`)."""
    from medirl.predict import forecast  # torch: imported by the model's scoring only (module docstring)

    return forecast(model.net, _deterministic_only(model.variant, 0.0), model.lattice, windows, model.record.run.seed,
                    device, scene_maps=scene_maps).mean


def _validation_ade(model: TrainedModel, windows: Windows, device: "torch.device", scene_maps: "SceneMaps | None",
                    cv_blend: float | str) -> tuple[float, float]:
    """(weight, mean ADE) of ``model``'s deterministic forecast of ``windows`` under the blend setting ``cv_blend``:
    the weight :func:`medirl.blend.fit_blend` fits on them (``fit``), or the fixed weight (:mod:`medirl.choice`).
    Read from the fit its record holds where it has one on these windows (the run's, or the one the candidate's
    own job fitted on the same cell's validation windows), else forecast."""
    fit = model.record.cv_blend_fit
    if fit is not None and fit.n_val == len(windows) and (cv_blend == FIT or float(cv_blend) in fit.grid):
        if cv_blend == FIT:
            return fit.weight, min(fit.val_ade)
        return float(cv_blend), fit.val_ade[fit.grid.index(float(cv_blend))]
    policy = _unblended_forecast(model, windows, device, scene_maps)
    if cv_blend == FIT:
        fit = fit_blend(policy, windows.obs, windows.fut)
        return fit.weight, min(fit.val_ade)
    return float(cv_blend), float(blend_ades(policy, constant_velocity(windows.obs, HORIZON), windows.fut,
                                             grid=(float(cv_blend),))[0])


def choose_deterministic(model: TrainedModel, candidates: Sequence[TrainedModel], windows: Windows,
                         device: "torch.device", scene_maps: "SceneMaps | None" = None) -> TrainedModel:
    """``model`` with the network that gives its deterministic forecast chosen on ``windows`` (the run's validation
    windows) and recorded in its record (:attr:`~medirl.record.RunRecord.deterministic_choice`, :mod:`medirl.choice`);
    a variant without ``deterministic_from`` is returned as it is.

    ``candidates``: the networks of the entries ``deterministic_from`` names, in its order, each trained in
    ``model``'s cell with its seed (else a ValueError naming the candidate's run). Call after
    :func:`fit_forecast_settings`: with ``cv_blend: fit`` the run's own validation ADE is the one its fit recorded.
    No test window is involved; the networks are unchanged.
    """
    names = model.variant.predict.deterministic_from
    if not names:
        return model
    run = model.record.run
    given = tuple(c.record.run.method for c in candidates)
    if given != names:
        raise ValueError(f"{run.path()}: deterministic_from is {list(names)}, but the networks of {list(given)} were given")
    for candidate in candidates:
        if dataclasses.replace(candidate.record.run, method=run.method) != run:
            raise ValueError(f"{candidate.record.run.model_json()}: trained in another cell or with another seed "
                             f"than {run.path()}, so it cannot give that run's deterministic forecast")
    if len(windows) == 0:
        raise ValueError(f"{run.path()}: deterministic_from is set but the run has no validation windows to choose on")
    setting = model.variant.predict.cv_blend
    scores = [_validation_ade(m, windows, device, scene_maps, setting) for m in (model, *candidates)]
    entries = (run.method,) + names
    ades = tuple(float(a) for _, a in scores)
    choice = DeterministicChoice(candidates=entries, weights=tuple(float(w) for w, _ in scores), val_ade=ades,
                                 n_val=len(windows), chosen=choose(entries, ades))
    return dataclasses.replace(model, record=dataclasses.replace(model.record, deterministic_choice=choice))


def baseline_forecast(entry: BaselineSpec, train: Windows, test: Windows, sampler: Mapping[str, Any],
                      seed: int) -> tuple[Forecast, Any]:
    """The forecasts of baseline ``entry`` for ``test`` and what it fitted on ``train`` (None if nothing).

    ``sampler``: ``n_samples``, ``draws``, ``reduction``, ``kde_samples`` (ignored by a deterministic kind).
    """
    kind = entry.kind_spec
    horizon = test.fut.shape[1]
    mean = kind.forecast(test.obs, horizon=horizon)
    nan = np.full(len(test), np.nan)
    if kind.draws is None:
        return Forecast(mean=mean, samples=None, raw_samples=None, kde_nll=nan, move_accuracy=nan), None
    # torch (the KDE, the clustering): imported by a stochastic kind only (module docstring)
    from medirl.kde import kde_nll_of_lines
    from medirl.sampling import reduce_straight_lines

    k, draws, n_kde = sampler["n_samples"], sampler["draws"], sampler["kde_samples"]
    samples, raw, nll, fitted = [], [], [], None
    for i, (rows, part) in enumerate(test.chunks(CHUNK)):
        release_freed_memory()  # the previous chunk's draws (medirl.footprint.release_freed_memory)
        steps, fitted = kind.draws(train, part, max(draws, n_kde), (seed, i), entry)
        origin = part.obs[:, -1, :2].astype(np.float64)
        samples.append(reduce_straight_lines(origin, steps[:, :draws], mean[rows], k,
                                             kind.reduction or sampler["reduction"]))
        raw.append(straight_lines(origin, steps[:, :k], horizon))
        nll.append(kde_nll_of_lines(origin, steps[:, :n_kde], part.fut[..., :2]))
    return Forecast(mean=mean, samples=np.concatenate(samples), raw_samples=np.concatenate(raw),
                    kde_nll=np.concatenate(nll), move_accuracy=nan), fitted
