"""Adam with torch's fused kernel, without ``torch.optim``'s start-up cost.

Why not ``torch.optim.Adam``: every ``torch.optim.Optimizer`` imports torch's
compiler stack (``torch._dynamo``) the first time it is built or stepped
(``Optimizer.__init__`` is wrapped by ``torch._disable_dynamo`` and ``step`` by
``_use_grad_for_differentiable``), which took 1.2-1.4 s of every training job of
the study (measured on the 2-core development machine, torch 2.13), about as long
as training a ``seed_scale`` model. :class:`FusedAdam` calls the same fused kernel
(``torch._fused_adam_``, what ``torch.optim.Adam(fused=True)`` runs) on the same
state, so the weights it produces are bit-identical (``tests/test_optim.py``).

Update (Kingma & Ba 2015, Alg. 1, with L2 weight decay ``lambda`` added to the
gradient as ``torch.optim.Adam`` does): ``g = grad + lambda * theta``,
``m = beta1 m + (1 - beta1) g``, ``v = beta2 v + (1 - beta2) g^2``,
``theta -= lr * (m / (1 - beta1^t)) / (sqrt(v / (1 - beta2^t)) + eps)``.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch

__all__ = ["FusedAdam"]


class FusedAdam:
    """Adam over a fixed list of parameters (the subset of ``torch.optim.Adam`` that training uses).

    Parameters whose ``grad`` is None at a step are skipped for that step, as in
    ``torch.optim.Adam``; their moments and step count are left as they were.
    """

    def __init__(self, params: Iterable[torch.nn.Parameter], lr: float = 1e-3, betas: tuple[float, float] = (0.9, 0.999),
                 eps: float = 1e-8, weight_decay: float = 0.0) -> None:
        self.params = list(params)
        if not self.params:
            raise ValueError("FusedAdam: empty parameter list")
        if lr <= 0 or eps <= 0 or weight_decay < 0 or not all(0 <= b < 1 for b in betas):
            raise ValueError(f"FusedAdam: bad hyper-parameters lr={lr}, betas={betas}, eps={eps}, "
                             f"weight_decay={weight_decay}")
        self.lr, self.betas, self.eps, self.weight_decay = lr, betas, eps, weight_decay
        self.exp_avg = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        # float32 step counters on the parameter's device, as torch.optim.Adam keeps them when fused.
        self.steps = [torch.zeros((), dtype=torch.float32, device=p.device) for p in self.params]

    def zero_grad(self) -> None:
        """Drop the gradients (``set_to_none=True`` semantics)."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One Adam update of every parameter that has a gradient."""
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        if not live:
            return
        params = [self.params[i] for i in live]
        steps = [self.steps[i] for i in live]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, [p.grad for p in params], [self.exp_avg[i] for i in live],
                           [self.exp_avg_sq[i] for i in live], [], steps, lr=self.lr, beta1=self.betas[0],
                           beta2=self.betas[1], weight_decay=self.weight_decay, eps=self.eps, amsgrad=False,
                           maximize=False, grad_scale=None, found_inf=None)
