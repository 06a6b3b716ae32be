"""Training and the forecast on a GPU (``device: auto`` picks CUDA where there is one).

Runs only where torch sees a CUDA device; elsewhere every test here is skipped, saying why.
On a GPU the float32 reductions round differently, so the comparison with the CPU is to
tolerances, not bit for bit.
"""

import numpy as np
import pytest
import torch

from factories import random_walkers, run_key
from medirl.predict import forecast
from medirl.train import train_variant
from medirl.variant import resolve_variant

pytestmark = pytest.mark.skipif(
    not torch.cuda.is_available(),
    reason=(f"no CUDA device here (torch {torch.__version__}, "
            + ("a CPU-only build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}, no GPU visible")
            + "): the forecast and training on a GPU are checked where torch sees one"))

CPU, GPU = torch.device("cpu"), torch.device("cuda")
SETTINGS = {"state_dims": ["x", "y"], "hidden_sizes": [32], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
            "forward_moves": 2, "side_moves": 1, "action_reward": True, "n_samples": 6, "oversample": 200,
            "kde_samples": 300, "epochs": 2, "batch_size": 16, "timing": "expected_moves"}


def quiet(_message: str) -> None:
    pass


def test_training_and_the_forecast_run_on_the_gpu_and_agree_with_the_cpu():
    variant = resolve_variant(SETTINGS, {}, "gpu")
    train, val, test = random_walkers(64, seed=1), random_walkers(16, seed=2), random_walkers(40, seed=3)
    on_cpu = train_variant(train, val, variant, run_key(0), device=CPU, progress=quiet)
    torch.cuda.reset_peak_memory_stats()
    on_gpu = train_variant(train, val, variant, run_key(0), device=GPU, progress=quiet)
    assert torch.cuda.max_memory_allocated() > 0
    assert all(p.device.type == "cuda" for p in on_gpu.model.net.parameters())
    for cpu_row, gpu_row in zip(on_cpu.history, on_gpu.history):
        assert gpu_row["train_loss"] == pytest.approx(cpu_row["train_loss"], rel=1e-2)
        assert gpu_row["val_loss"] == pytest.approx(cpu_row["val_loss"], rel=1e-2)
    gpu = forecast(on_gpu.model.net, on_gpu.model.variant, on_gpu.model.lattice, test, seed=4, device=GPU)
    cpu_net = on_gpu.model.net.to(CPU)
    cpu = forecast(cpu_net, on_gpu.model.variant, on_gpu.model.lattice, test, seed=4, device=CPU)
    # The expected-moves forecast reads no draw: the same to float32 rounding.
    np.testing.assert_allclose(gpu.mean, cpu.mean, rtol=0, atol=1e-3)
    for a in (gpu.samples, gpu.raw_samples, gpu.kde_nll, gpu.move_accuracy):
        assert np.isfinite(a).all()
    # The draws come from the same uniforms; a float32 rounding may flip a rare move.
    assert np.mean(np.all(gpu.raw_samples == cpu.raw_samples, axis=(2, 3))) > 0.95
    assert abs(np.mean(gpu.kde_nll) - np.mean(cpu.kde_nll)) < 0.05
