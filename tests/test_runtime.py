"""medirl.runtime: device selection, thread control, seeding."""

from __future__ import annotations

import os
import random
import subprocess
import sys

import numpy as np
import pytest
import torch

from medirl import runtime
from medirl.runtime import RuntimeConfig, configure_threads, seed_everything, select_device


@pytest.fixture
def restore_torch_state():
    """Tests that change process-wide torch settings put them back for the rest of the suite."""
    threads = torch.get_num_threads()
    deterministic = torch.are_deterministic_algorithms_enabled()
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    env = {k: os.environ.get(k) for k in (*runtime.THREAD_ENV_VARS, "CUBLAS_WORKSPACE_CONFIG")}
    yield
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(deterministic, warn_only=warn_only)
    for k, v in env.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture
def fake_gpus(monkeypatch):
    """Pretend ``n`` GPUs are visible (torch.device objects need no real GPU)."""

    def install(n: int) -> None:
        monkeypatch.setattr(torch.cuda, "is_available", lambda: n > 0)
        monkeypatch.setattr(torch.cuda, "device_count", lambda: n)

    return install


# -- select_device ---------------------------------------------------------------


def test_auto_is_cpu_without_gpu(fake_gpus):
    fake_gpus(0)
    assert select_device("auto") == torch.device("cpu")


def test_auto_is_cuda_with_gpu(fake_gpus):
    fake_gpus(1)
    assert select_device("auto") == torch.device("cuda")


def test_cpu_is_cpu_even_with_gpu(fake_gpus):
    fake_gpus(2)
    assert select_device("cpu") == torch.device("cpu")


def test_explicit_cuda_without_gpu_is_an_error_not_a_fallback(fake_gpus):
    fake_gpus(0)
    with pytest.raises(ValueError, match=r"config\.device: 'cuda' requested but CUDA is unavailable"):
        select_device("cuda", where="config.device")


def test_cuda_index_must_be_visible(fake_gpus):
    fake_gpus(2)
    assert select_device("cuda:1") == torch.device("cuda", 1)
    with pytest.raises(ValueError, match=r"'cuda:2' requested but only 2 GPU"):
        select_device("cuda:2")


@pytest.mark.parametrize("bad", ["gpu", "CUDA", "cuda:", "cuda:x", " cpu", "", 0, None])
def test_unknown_device_names_the_key(bad):
    with pytest.raises(ValueError, match=r"^runtime\.device: .* is not a device"):
        select_device(bad, where="runtime.device")


def test_real_cuda_request_matches_this_machine():
    """On a CPU-only torch build (this project's CI) an explicit cuda request must fail;
    on a GPU machine it must give a cuda device."""
    if torch.cuda.is_available():
        assert select_device("cuda").type == "cuda"
    else:
        with pytest.raises(ValueError, match="CUDA is unavailable"):
            select_device("cuda")


# -- configure_threads -------------------------------------------------------------


def test_configure_threads_sets_torch_pools_and_env_in_a_fresh_process():
    """In a fresh interpreter both pools take the job's thread count, and a second
    call (a script configuring twice) changes the intra-op pool without raising."""
    code = (
        "import os, torch\n"
        "from medirl.runtime import configure_threads, THREAD_ENV_VARS\n"
        "assert configure_threads(1) == 1\n"
        "print(torch.get_num_threads(), torch.get_num_interop_threads(),"
        " *[os.environ[v] for v in THREAD_ENV_VARS])\n"
        "torch.ones(1000).sum()\n"
        "assert configure_threads(2) == 2\n"
        "print(torch.get_num_threads())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.splitlines()
    assert first.split() == ["1", "1", "1", "1", "1"]
    assert second == "2"


def test_configure_threads_in_process(restore_torch_state):
    assert configure_threads(1) == 1
    assert torch.get_num_threads() == 1
    assert all(os.environ[v] == "1" for v in runtime.THREAD_ENV_VARS)


@pytest.mark.parametrize("bad", [0, -2, 1.5, "2", True, None])
def test_configure_threads_rejects_non_positive_integers(bad, restore_torch_state):
    with pytest.raises(ValueError, match="threads: expected a positive integer"):
        configure_threads(bad)


# -- seed_everything ---------------------------------------------------------------


def _draws():
    return random.random(), float(np.random.rand()), torch.randn(3).tolist(), torch.randint(0, 10**6, (1,)).item()


def test_same_seed_same_draws_different_seed_different_draws(restore_torch_state):
    seed_everything(1234)
    a = _draws()
    seed_everything(1234)
    b = _draws()
    seed_everything(1235)
    c = _draws()
    assert a == b
    # Every generator must be reseeded, not only one of them.
    assert all(x != y for x, y in zip(a, c))


def test_seed_beyond_32_bits_is_accepted(restore_torch_state):
    seed_everything(2**40 + 5)
    a = _draws()
    seed_everything(2**40 + 5)
    assert _draws() == a


def test_deterministic_switch_applies_on_cuda_only(restore_torch_state):
    torch.use_deterministic_algorithms(False)
    seed_everything(0, deterministic=False)
    assert not torch.are_deterministic_algorithms_enabled()
    seed_everything(0, deterministic=True)
    if not torch.cuda.is_available():
        # CPU kernels are deterministic for a fixed thread count; the switch stays off.
        assert not torch.are_deterministic_algorithms_enabled()
        return
    assert torch.are_deterministic_algorithms_enabled()
    assert torch.is_deterministic_algorithms_warn_only_enabled()
    assert torch.backends.cudnn.deterministic and not torch.backends.cudnn.benchmark
    assert os.environ["CUBLAS_WORKSPACE_CONFIG"]


@pytest.mark.parametrize("bad", [-1, 1.0, "3", None, False])
def test_bad_seed(bad):
    with pytest.raises(ValueError, match="seed: expected a non-negative integer"):
        seed_everything(bad)


# -- RuntimeConfig -----------------------------------------------------------------


def test_from_dict_defaults_and_values():
    assert RuntimeConfig.from_dict({}) == RuntimeConfig(device="auto", deterministic=True)
    cfg = RuntimeConfig.from_dict({"device": "cuda:0", "deterministic": False})
    assert (cfg.device, cfg.deterministic) == ("cuda:0", False)


@pytest.mark.parametrize(
    "d, message",
    [
        ({"devise": "cpu"}, r"^config\.devise: unknown key"),
        ({"device": "tpu"}, r"^config\.device: 'tpu' is not a device"),
        ({"deterministic": "yes"}, r"^config\.deterministic: expected true/false"),
        (["device"], r"^config: expected a mapping"),
    ],
)
def test_from_dict_errors_name_the_key(d, message):
    with pytest.raises(ValueError, match=message):
        RuntimeConfig.from_dict(d, where="config")


def test_setup_configures_everything_and_returns_the_device(restore_torch_state, fake_gpus):
    fake_gpus(0)
    device = RuntimeConfig(device="auto").setup(threads=1, seed=3)
    assert device == torch.device("cpu")
    assert torch.get_num_threads() == 1
    a = torch.randn(2).tolist()
    seed_everything(3)
    assert torch.randn(2).tolist() == a


def test_setup_with_unavailable_device_changes_nothing(restore_torch_state, fake_gpus):
    fake_gpus(0)
    before = torch.get_num_threads()
    target = 1 if before != 1 else 2
    with pytest.raises(ValueError, match="CUDA is unavailable"):
        RuntimeConfig(device="cuda").setup(threads=target, seed=0)
    assert torch.get_num_threads() == before
