"""Folding inference-mode batch norm into the preceding convolution."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["fold_batchnorm"]


def fold_batchnorm(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> None:
    """Make ``conv`` compute ``bn(conv(x))`` (eval mode), in place; ``bn`` is then redundant.

    ``bn(y) = γ (y − μ) / √(σ² + ε) + β``, so with ``k = γ / √(σ² + ε)`` per output
    channel: ``w' = k·w`` and ``b' = k·(b − μ) + β``.
    """
    if bn.running_mean is None or bn.running_var is None:  # pragma: no cover - eval BN only
        raise ValueError("batch norm without running statistics cannot be folded")
    with torch.no_grad():
        k = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        bias = conv.bias if conv.bias is not None else torch.zeros_like(bn.running_mean)
        conv.weight.mul_(k.view(-1, 1, 1, 1))
        conv.bias = nn.Parameter((bias - bn.running_mean) * k + bn.bias)
