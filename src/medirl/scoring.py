"""A baseline entry's forecasts of a cell's test windows, in the form of a model's (:class:`medirl.predict.Forecast`).

A deterministic kind gives its forecast alone. A stochastic kind draws
``max(draws, kde_samples)`` trajectories per window once (the study's shared sampler,
:attr:`medirl.study.Study.sampler`), like :func:`medirl.predict.forecast`: the first
``draws`` are reduced to K (the kind's own reduction, e.g. ``none`` for CVM-S, else the
shared one, :func:`medirl.sampling.reduce_samples`), the first K are also kept as drawn
(``raw_samples``), and the first ``kde_samples`` give the KDE-NLL of the truth
(:func:`medirl.kde.kde_nll`). Windows go in chunks of :data:`CHUNK` (2000 draws of the 24 334
univ windows would be 9 GB at once), chunk ``i`` drawing from the generator seeded ``(seed, i)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from medirl.baselines import BaselineSpec
from medirl.data.windows import Windows
from medirl.kde import kde_nll
from medirl.predict import Forecast
from medirl.sampling import reduce_samples

__all__ = ["baseline_forecast"]

CHUNK = 512
"""Test windows drawn, reduced and scored together."""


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
    k, draws, n_kde = sampler["n_samples"], sampler["draws"], sampler["kde_samples"]
    samples, raw, nll, fitted = [], [], [], None
    for i, (rows, part) in enumerate(test.chunks(CHUNK)):
        trajectories, fitted = kind.draws(train, part, max(draws, n_kde), (seed, i), entry)
        samples.append(reduce_samples(trajectories[:, :draws], mean[rows], k, kind.reduction or sampler["reduction"]))
        raw.append(trajectories[:, :k])
        nll.append(kde_nll(trajectories[:, :n_kde], part.fut[..., :2]))
    return Forecast(mean=mean, samples=np.concatenate(samples), raw_samples=np.concatenate(raw),
                    kde_nll=np.concatenate(nll), move_accuracy=nan), fitted
