"""A model job's memory, estimated from its settings before any job starts (no torch).

:meth:`medirl.study.Study.from_config` refuses a variant whose estimate exceeds
:data:`MODEL_JOB_MEM_MB`, the memory the Snakemake rule ``model`` declares
(``workflow/rules/models.smk`` reads it from here), so that a lattice too large for a
job (``cells_forward: 300, cells_side: 150`` climbed to 8 GB in a minute before a
torch allocation error) is an error naming its config key instead of a failed job.

The estimate counts only arrays a job certainly holds at once, so it is a lower
bound (:func:`model_job_parts`):

* ``policy``: the log-policy ``(rows, H, S, A)`` float32 of one forecast chunk, or of a
  training batch with its gradient (a batch is at most the subset's training windows, twice
  that with ``mirror``);
* ``rollouts``: one forecast chunk's ``max(oversample, kde_samples)`` drawn state paths (int64)
  with their lattice cells (float32, what the KDE-NLL reads), and the ``oversample`` draws that
  are reduced, in world metres (float64);
* ``networks``: every layer of the network, its weights, gradients and two Adam moments
  (float32) -- the ``dense`` network's input counted as one channel per pooled block, the
  ``cellwise`` one's hidden activations per state of a batch -- and for ``dense`` its ``(blocks, S)`` pooling matrix (built twice: :func:`medirl.model.pooling_matrix`);
* ``inputs``: the network inputs of the training windows (twice that many with ``mirror``) and of
  the validation windows, held through training (:func:`medirl.train.prepare_inputs`): per window
  one float32 per channel (:func:`medirl.channels.channel_names`) and state, or pooled block for
  ``dense``; only where the subset names its counts (every window of a split is not known here).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import math
from collections.abc import Iterator

from medirl.channels import channel_names
from medirl.settings import HORIZON

__all__ = ["FORECAST_CHUNK", "MODEL_JOB_MEM_MB", "mapped_allocations", "model_job_mb", "model_job_parts",
           "release_freed_memory", "reuse_freed_memory"]

FORECAST_CHUNK = 512
"""Windows per forecast pass (:mod:`medirl.predict`; a chunk's oversampled rollouts are held at once)."""

MODEL_JOB_MEM_MB = 4000
"""Memory (MB) the rule ``model`` declares (``resources: mem_mb``) and the estimate must fit."""

_FLOAT32, _FLOAT64, _INT64 = 4, 8, 8
_ADAM_COPIES = 4
"""Weights, gradients and Adam's two moments."""
_MB = 2 ** 20


def model_job_parts(variant, test_windows: int | None, train_windows: int | None = None,
                    val_windows: int | None = None) -> dict[str, float]:
    """Lower bounds (MB, 2**20 bytes) on the parts of a model job's memory: ``policy``, ``rollouts``,
    ``networks`` and ``inputs`` (module docstring).

    ``test_windows``, ``train_windows`` and ``val_windows`` are its subset's counts (None: every
    window, at least a full chunk and a full batch, and no inputs counted; 0 for a job that trains
    nothing, a forecast-only entry's).
    """
    states, moves = variant.lattice.n_states, variant.lattice.n_actions
    chunk = FORECAST_CHUNK if test_windows is None else min(FORECAST_CHUNK, max(int(test_windows), 1))
    batch = variant.train.batch_size
    if train_windows is not None:
        batch = min(batch, max(int(train_windows), 1) * (2 if variant.train.mirror else 1))
    rows = max(chunk, 2 * batch)  # a batch's log-policy and its gradient
    policy = rows * HORIZON * states * moves * _FLOAT32
    predict = variant.predict
    drawn = max(predict.draws, predict.kde_samples)
    rollouts = chunk * drawn * HORIZON * (_INT64 + 2 * _FLOAT32) + chunk * predict.draws * HORIZON * 2 * _FLOAT64
    model = variant.model
    widths = list(model.hidden_sizes)
    if model.architecture == "dense":
        lat = variant.lattice
        blocks = (math.ceil((lat.cells_back + 1 + lat.cells_forward) / model.dense_pool)
                  * math.ceil((2 * lat.cells_side + 1) / model.dense_pool))
        dims = [blocks, *widths, states]
        pooling = 2 * blocks * states * _FLOAT32  # the (blocks, S) pooling matrix, built twice (medirl.model)
        activations = 0
        positions = blocks  # an input per pooled block
    else:
        dims = [1, *widths, 1]  # per state; the input channels are not known here (a few dozen weights each)
        pooling = 0
        activations = 2 * batch * states * sum(widths) * _FLOAT32  # each hidden layer's output and its gradient
        positions = states
    weights = sum(a * b for a, b in zip(dims, dims[1:]))
    networks = _ADAM_COPIES * _FLOAT32 * weights + activations + pooling
    held = int(train_windows or 0) * (2 if variant.train.mirror else 1) + int(val_windows or 0)
    inputs = held * positions * len(channel_names(variant.features)) * _FLOAT32
    return {"policy": policy / _MB, "rollouts": rollouts / _MB, "networks": networks / _MB, "inputs": inputs / _MB}


def model_job_mb(variant, test_windows: int | None, train_windows: int | None = None,
                 val_windows: int | None = None) -> float:
    """Lower bound (MB, 2**20 bytes) on the memory of a model job of ``variant``: the sum of
    :func:`model_job_parts`."""
    return sum(model_job_parts(variant, test_windows, train_windows, val_windows).values())


@functools.cache
def _libc_function(name: str):
    """A function of glibc (``malloc_trim``, ``mallopt``), or None where the C library has none (macOS, musl)."""
    try:
        return getattr(ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6"), name)
    except (OSError, AttributeError):
        return None


M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4
"""glibc's ``mallopt`` parameters (``malloc.h``)."""
DEFAULT_MMAP_MAX = 65536
"""glibc's default ``M_MMAP_MAX``: the most blocks it maps at once."""
NEVER_TRIM = 2 ** 31 - 1
"""Largest ``M_TRIM_THRESHOLD`` (bytes) ``mallopt`` takes: the heap's free top is kept below 2 GB."""
_heap_only = False
"""Whether :func:`reuse_freed_memory` took effect in this process (:func:`mapped_allocations` restores it)."""


def reuse_freed_memory() -> bool:
    """Serve the C allocations of this process from glibc's heap (but those within
    :func:`mapped_allocations`) and keep the heap's freed top, so
    that an array freed is reused by the next one of its size (``mallopt(M_MMAP_MAX, 0)``,
    ``mallopt(M_TRIM_THRESHOLD, NEVER_TRIM)``); True where the C library took both, False elsewhere.

    Why: glibc maps every block above its mmap threshold (at most 32 MB) afresh and unmaps it when it
    is freed, so each training step's gradient of a 42 MB first layer (the paper's network) and each
    batch's 38 MB log-policy (``extended``) are fresh pages that the kernel faults in and zeroes, step
    after step: about a quarter of a training epoch of ``original`` (docs/performance.md). The forecast's chunks
    still hand their freed pages back (:func:`release_freed_memory`: ``malloc_trim`` releases the free
    pages of the heap too), so a job's memory does not grow with its test windows."""
    global _heap_only
    mallopt = _libc_function("mallopt")
    if mallopt is None:
        return False
    _heap_only = bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, NEVER_TRIM))
    return _heap_only


@contextlib.contextmanager
def mapped_allocations() -> Iterator[None]:
    """Within the block, glibc maps each allocation above its mmap threshold on its own (its default), also
    after :func:`reuse_freed_memory`; the arrays allocated there are unmapped when they are freed.

    Why: a run's network inputs (hundreds of MB, :func:`medirl.train.prepare_inputs`) and their
    temporaries (feature chunks, the statistics' float64 chunks), served from the heap, stay resident there
    once freed (the heap keeps its freed pages for the training steps): on zara1's benchmark cell the heap
    held 0.9 to 2.4 GB of freed memory at the first epoch, varying from run to run, and the job's peak grew
    with each seed. Mapped, they go back to the system when they are freed (docs/performance.md)."""
    mallopt = _libc_function("mallopt") if _heap_only else None
    if mallopt is None:
        yield
        return
    mallopt(M_MMAP_MAX, DEFAULT_MMAP_MAX)
    try:
        yield
    finally:
        mallopt(M_MMAP_MAX, 0)


def release_freed_memory() -> None:
    """Return the C heap's freed pages to the system (glibc's ``malloc_trim(0)``; nothing elsewhere).

    A forecast of many chunks allocates and frees arrays of many sizes; glibc's dynamic mmap
    threshold then serves them from its heap, whose freed pages it keeps, so that a job's memory
    grew with every chunk: 24 334 univ test windows took a model job to 7.9 GB, against 1.4 GB with
    this call once per chunk (:mod:`medirl.predict`, :mod:`medirl.scoring`)."""
    trim = _libc_function("malloc_trim")
    if trim is not None:
        trim(0)
