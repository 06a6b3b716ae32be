"""Where and how a job computes: torch device, thread count, seeds.

Every workflow script that touches torch calls, before any tensor work::

    from medirl.runtime import RuntimeConfig
    device = RuntimeConfig.from_dict({"device": snakemake.config["device"]}, where="config").setup(
        threads=snakemake.threads, seed=seed
    )

so that a job uses exactly the cores Snakemake (or SLURM, through the profile's
``set-threads``) gave it, and the same seed gives the same numbers on a laptop, on
a cluster node and in CI.

Why threads matter for reproducibility, not only for speed: torch splits CPU
reductions (sums in the loss, ``logsumexp`` in soft value iteration) into one
partial sum per thread, so the rounding — and after a few epochs of training the
metrics — depend on the thread count. A run is bit-for-bit repeatable only with
the same threads per job; the SLURM profile therefore gives each rule the threads
its Snakefile declares.
"""

from __future__ import annotations

import os
import random
import re
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import torch

from medirl.configuration import check, parse_config
from medirl.footprint import reuse_freed_memory

#: Accepted device settings: ``auto`` (cuda when available, else cpu), ``cpu``,
#: ``cuda`` or ``cuda:N`` (N = index among the GPUs the job can see, which on
#: SLURM are the ones it was allocated through CUDA_VISIBLE_DEVICES).
_DEVICE_RE = re.compile(r"^(auto|cpu|cuda(:[0-9]+)?)$")

#: Environment variables read by the OpenMP / BLAS runtimes when they start.
#: Setting them cannot resize a pool that is already running in this process,
#: but it does bind every library loaded later and every child process.
THREAD_ENV_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def select_device(setting: str, where: str = "device") -> torch.device:
    """The torch device for a config value ``auto`` / ``cpu`` / ``cuda`` / ``cuda:N``.

    ``auto`` picks ``cuda`` when ``torch.cuda.is_available()``, else ``cpu``. An
    explicit ``cuda`` on a machine without a usable GPU is an error rather than a
    silent fall-back to cpu: a study meant for a GPU would otherwise run (slowly,
    and with different numerics) on the wrong device. ``where`` names the config
    key in error messages.
    """
    if not isinstance(setting, str) or not _DEVICE_RE.match(setting):
        raise ValueError(f"{where}: {setting!r} is not a device; use auto, cpu, cuda or cuda:N")
    if setting == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if setting == "cpu":
        return torch.device("cpu")
    if not torch.cuda.is_available():
        build = "this torch build has no CUDA support" if torch.version.cuda is None else "no GPU is visible"
        raise ValueError(
            f"{where}: {setting!r} requested but CUDA is unavailable ({build}, torch {torch.__version__}); "
            "use device: auto or cpu, or run on a GPU node (SLURM: set gres/gpus for the rule)"
        )
    device = torch.device(setting)
    if device.index is not None and device.index >= torch.cuda.device_count():
        raise ValueError(
            f"{where}: {setting!r} requested but only {torch.cuda.device_count()} GPU(s) are visible"
        )
    return device


def configure_threads(n: int) -> int:
    """Make torch (and OpenMP/BLAS) in this process use exactly ``n`` threads.

    Call it with ``snakemake.threads`` at the top of a job script. Sets
    ``torch.set_num_threads(n)`` (intra-op pool), the inter-op pool when this
    process has not started it yet (torch allows that call only once, before any
    parallel work; later calls raise, so a second configuration keeps the first
    inter-op size, which does not affect results), and the variables in
    :data:`THREAD_ENV_VARS`. Returns the intra-op thread count now in effect.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"threads: expected a positive integer, got {n!r}")
    for var in THREAD_ENV_VARS:
        os.environ[var] = str(n)
    torch.set_num_threads(n)
    if torch.get_num_interop_threads() != n:
        try:
            torch.set_num_interop_threads(n)
        except RuntimeError:
            # Already started (torch raises rather than resizing); see docstring.
            pass
    return torch.get_num_threads()


def seed_everything(seed: int, deterministic: bool = True) -> None:
    """Seed Python's ``random``, NumPy's global generator and torch (CPU and all GPUs).

    With ``deterministic``, and only where CUDA is available, also asks torch for
    deterministic kernels: ``torch.use_deterministic_algorithms(True, warn_only=True)``
    (ops without a deterministic kernel warn instead of failing the job), cuDNN
    autotuning off and cuDNN deterministic, and ``CUBLAS_WORKSPACE_CONFIG`` for
    deterministic cuBLAS (read when CUDA initialises, so it is set only if not
    already given). On the CPU that switch would cost start-up time and change
    nothing (see the comment below); CPU runs are reproducible through a fixed
    thread count (:func:`configure_threads`).
    Code that needs its own stream should still take an explicit
    ``torch.Generator`` / ``numpy.random.default_rng(seed)``; this covers library
    code that draws from the global generators.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    random.seed(seed)
    # NumPy's legacy global seed must fit in 32 bits.
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)  # also seeds every CUDA device
    # Only CUDA has nondeterministic kernels among the ops medirl uses (index_add,
    # cuBLAS reductions); on the CPU, with the thread count fixed, they are
    # deterministic already. The switch is skipped there because it imports torch's
    # compiler stack, about 1.5 s of start-up in every one of the study's jobs.
    if deterministic and torch.cuda.is_available():
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True


@dataclass(frozen=True)
class RuntimeConfig:
    """How a job runs torch: the ``device`` config key plus the determinism switch."""

    device: str = "auto"
    """``auto`` (cuda when available, else cpu), ``cpu``, ``cuda`` or ``cuda:N`` (config key ``device``)."""
    deterministic: bool = True
    """Ask torch for deterministic kernels (see :func:`seed_everything`)."""

    def __post_init__(self) -> None:
        check(_DEVICE_RE.match(self.device) is not None, "device",
              f"{self.device!r} is not a device; use auto, cpu, cuda or cuda:N")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "runtime") -> "RuntimeConfig":
        """Build from a mapping; unknown keys and bad values raise ``ValueError`` naming ``where.key``."""
        return parse_config(cls, d, where)

    def setup(self, threads: int, seed: int, where: str = "device") -> torch.device:
        """Select the device, keep freed memory for reuse (:func:`medirl.footprint.reuse_freed_memory`),
        use ``threads`` threads, seed everything; return the device.

        The device is resolved first so that a bad or unavailable ``device`` fails
        before this process's torch state is changed.
        """
        device = select_device(self.device, where=where)
        reuse_freed_memory()  # a training step's large arrays reused, not faulted in afresh (medirl.footprint)
        configure_threads(threads)
        seed_everything(seed, deterministic=self.deterministic)
        return device
