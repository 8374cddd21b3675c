"""Darknet cfg text for the tests, one call a section: ``cfg(net(32, 32), conv(8), ...)``."""

from __future__ import annotations


def section(kind: str, **keys: object) -> str:
    """``[kind]`` and a ``key=value`` line a key, in order."""
    return "".join([f"[{kind}]\n", *(f"{key}={value}\n" for key, value in keys.items())])


def cfg(*sections: str) -> str:
    """The sections one after the other, a blank line between two."""
    return "\n".join(sections)


def net(width: int, height: int, **keys: object) -> str:
    """The ``[net]`` section of an RGB network of that input size."""
    return section("net", width=width, height=height, channels=3, **keys)


def conv(
    filters: int,
    size: int = 3,
    stride: int = 1,
    activation: str = "leaky",
    batch_normalize: bool = True,
) -> str:
    """A padded ``[convolutional]`` section (``batch_normalize=1`` unless told otherwise)."""
    norm = {"batch_normalize": 1} if batch_normalize else {}
    keys = {"filters": filters, "size": size, "stride": stride, "pad": 1}
    return section("convolutional", **norm, **keys, activation=activation)


def head(filters: int, activation: str = "linear") -> str:
    """The 1×1 convolution without batch norm that feeds a ``[yolo]`` or ``[region]`` head."""
    return conv(filters, size=1, activation=activation, batch_normalize=False)


def maxpool(size: int, stride: int) -> str:
    """A ``[maxpool]`` section."""
    return section("maxpool", size=size, stride=stride)


def route(layers: str | int, **keys: object) -> str:
    """A ``[route]`` section."""
    return section("route", layers=layers, **keys)
