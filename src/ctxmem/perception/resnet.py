"""ResNet-18 in plain torch, with torchvision's parameter names (paper §II-B).

The paper embeds every detected crop with an ImageNet ResNet-18 whose last
layer is removed: the 512-d globally pooled activations of ``layer4`` are the
features its nearest-class-mean classifier works on. This module rebuilds the
network without torchvision; attribute names and shapes are exactly those of
``torchvision.models.resnet18``,
so torchvision's ``resnet18-f37072fd.pth`` loads with ``strict=True``:

>>> import torch
>>> from ctxmem.perception.resnet import ResNet18
>>> model = ResNet18().eval()
>>> model.features(torch.zeros(2, 3, 224, 224)).shape
torch.Size([2, 512])

References
----------
.. [1] K. He, X. Zhang, S. Ren, J. Sun, "Deep Residual Learning for Image
   Recognition", CVPR 2016.
"""

from __future__ import annotations

import copy

from ctxmem.exceptions import MissingDependencyError

try:
    import torch
    from torch import nn
except ImportError as e:  # a core-only install
    raise MissingDependencyError(
        "'torch' is needed for perception; install it with: pip install 'ctxmem[perception]'"
    ) from e

from ctxmem.perception._fusion import fold_batchnorm

__all__ = ["BasicBlock", "ResNet18"]


class BasicBlock(nn.Module):
    """Two 3×3 convolutions with a residual connection (torchvision's ``BasicBlock``).

    Parameters
    ----------
    in_channels, out_channels : int
        Channels in and out.
    stride : int, default 1
        Stride of the first convolution; a 1×1 ``downsample`` projection is added
        when the stride or the channel count changes.
    """

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.downsample: nn.Sequential | None = None
        if stride != 1 or in_channels != out_channels:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, stride, bias=False),
                nn.BatchNorm2d(out_channels),
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C_in, H, W) → (N, C_out, H / stride, W / stride)."""
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        result: torch.Tensor = self.relu(out + identity)
        return result


class ResNet18(nn.Module):
    """ResNet-18 with torchvision's state-dict layout.

    Parameters
    ----------
    num_classes : int, default 1000
        Outputs of the final ``fc`` layer (ImageNet: 1000). :meth:`features`
        never uses ``fc``; it is kept so that ImageNet files load strictly.

    Attributes
    ----------
    feature_dim : int
        512, the length of :meth:`features` rows.

    Notes
    -----
    Inputs are ImageNet-normalised RGB batches, see
    :func:`ctxmem.perception.preprocess.imagenet_preprocess`.
    """

    feature_dim = 512

    def __init__(self, num_classes: int = 1000) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self.layer1 = nn.Sequential(BasicBlock(64, 64), BasicBlock(64, 64))
        self.layer2 = nn.Sequential(BasicBlock(64, 128, 2), BasicBlock(128, 128))
        self.layer3 = nn.Sequential(BasicBlock(128, 256, 2), BasicBlock(256, 256))
        self.layer4 = nn.Sequential(BasicBlock(256, 512, 2), BasicBlock(512, 512))
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        self.fc = nn.Linear(512, num_classes)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Everything before ``fc``: (N, 3, H, W) → (N, 512) pooled features."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return torch.flatten(self.avgpool(x), 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """ImageNet logits: (N, 3, H, W) → (N, num_classes)."""
        out: torch.Tensor = self.fc(self.features(x))
        return out

    def fused(self) -> ResNet18:
        """An inference copy with every batch norm folded into its convolution.

        Same outputs in eval mode (to float rounding), one pass less per layer;
        its state dict no longer has torchvision's layout.
        """
        model = copy.deepcopy(self).eval()
        pairs: list[tuple[nn.Module, str, str]] = [(model, "conv1", "bn1")]
        for layer in (model.layer1, model.layer2, model.layer3, model.layer4):
            for block in layer:
                pairs += [(block, "conv1", "bn1"), (block, "conv2", "bn2")]
                downsample = getattr(block, "downsample", None)
                if isinstance(downsample, nn.Sequential):
                    pairs.append((downsample, "0", "1"))
        for owner, conv, bn in pairs:
            fold_batchnorm(getattr(owner, conv), getattr(owner, bn))
            setattr(owner, bn, nn.Identity())
        return model
