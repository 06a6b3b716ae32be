"""A model job's memory, estimated from its settings before any job starts (no torch).

:meth:`medirl.study.Study.from_config` refuses a variant whose estimate exceeds
:data:`MODEL_JOB_MEM_MB`, the memory the Snakemake rule ``model`` declares
(``workflow/rules/models.smk`` reads it from here), so that a lattice too large for a
job (``cells_forward: 300, cells_side: 150`` climbed to 8 GB in a minute before a
torch allocation error) is an error naming its config key instead of a failed job.

The estimate counts only arrays a job certainly holds at once, so it is a lower
bound: the log-policy ``(rows, H, S, A)`` float32 of one forecast chunk (or of a
training batch with its gradient), the ``draws`` rollouts of that chunk (float64, in
lattice cells and in world metres), and for the ``dense`` network its ``(blocks, S)``
pooling matrix (built twice: :func:`medirl.model.pooling_matrix`) and its first and last
layers (their weights, gradients and two Adam moments, float32; the input counted as
one channel per pooled block).
"""

from __future__ import annotations

import math

from medirl.settings import HORIZON

__all__ = ["FORECAST_CHUNK", "MODEL_JOB_MEM_MB", "model_job_mb"]

FORECAST_CHUNK = 512
"""Windows per forecast pass (:mod:`medirl.predict`; a chunk's oversampled rollouts are held at once)."""

MODEL_JOB_MEM_MB = 4000
"""Memory (MB) the rule ``model`` declares (``resources: mem_mb``) and the estimate must fit."""

_FLOAT32, _FLOAT64 = 4, 8
_ADAM_COPIES = 4
"""Weights, gradients and Adam's two moments."""


def model_job_mb(variant, test_windows: int | None) -> float:
    """Lower bound (MB, 2**20 bytes) on the memory of a model job of ``variant`` (module docstring).

    ``test_windows`` is its subset's test count (None: every window, at least a full chunk).
    """
    states, moves = variant.lattice.n_states, variant.lattice.n_actions
    chunk = FORECAST_CHUNK if test_windows is None else min(FORECAST_CHUNK, max(int(test_windows), 1))
    rows = max(chunk, 2 * variant.train.batch_size)  # a batch's log-policy and its gradient
    policy = rows * HORIZON * states * moves * _FLOAT32
    rollouts = 2 * chunk * variant.predict.draws * HORIZON * 2 * _FLOAT64
    network = 0
    model = variant.model
    if model.architecture == "dense":
        lat = variant.lattice
        blocks = (math.ceil((lat.cells_back + 1 + lat.cells_forward) / model.dense_pool)
                  * math.ceil((2 * lat.cells_side + 1) / model.dense_pool))
        widths = list(model.hidden_sizes)
        first = widths[0] if widths else states
        last = widths[-1] if widths else blocks
        network = _ADAM_COPIES * _FLOAT32 * (blocks * first + (last * states if widths else 0))
        network += 2 * blocks * states * _FLOAT32  # the (blocks, S) pooling matrix, built twice (medirl.model)
    return (policy + rollouts + network) / 2 ** 20
