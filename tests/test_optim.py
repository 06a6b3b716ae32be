"""medirl.optim.FusedAdam: the same weights as torch.optim.Adam(fused=True), without importing torch._dynamo."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch

from medirl.optim import FusedAdam


def _net(seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Linear(7, 16), torch.nn.ReLU(), torch.nn.Linear(16, 3))


def _train(net: torch.nn.Module, optimiser, frozen_at: int | None = None) -> None:
    gen = torch.Generator().manual_seed(1)
    for step in range(6):
        x = torch.randn(5, 7, generator=gen)
        loss = (net(x) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        if frozen_at is not None and step >= frozen_at:
            net[2].bias.grad = None  # a parameter without a gradient is skipped, as torch.optim does
        optimiser.step()


@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
@pytest.mark.parametrize("frozen_at", [None, 3])
def test_same_weights_as_torch_adam_fused(weight_decay, frozen_at):
    ours, theirs = _net(0), _net(0)
    _train(ours, FusedAdam(ours.parameters(), lr=0.01, weight_decay=weight_decay), frozen_at)
    _train(theirs, torch.optim.Adam(theirs.parameters(), lr=0.01, weight_decay=weight_decay, fused=True), frozen_at)
    for a, b in zip(ours.state_dict().values(), theirs.state_dict().values()):
        assert torch.equal(a, b)
    assert not torch.equal(ours[0].weight, _net(0)[0].weight)  # it did train


def test_bad_hyper_parameters_are_errors():
    with pytest.raises(ValueError, match="empty parameter list"):
        FusedAdam([])
    with pytest.raises(ValueError, match="lr=-1"):
        FusedAdam(_net(0).parameters(), lr=-1)


def test_training_step_does_not_import_the_compiler_stack():
    code = ("import sys, torch; from medirl.optim import FusedAdam; net = torch.nn.Linear(3, 1); "
            "opt = FusedAdam(net.parameters()); net(torch.ones(2, 3)).sum().backward(); opt.step(); "
            "assert 'torch._dynamo' not in sys.modules, 'torch._dynamo imported'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
