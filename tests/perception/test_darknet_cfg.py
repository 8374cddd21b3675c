"""Darknet cfg keys: each one implemented (and checked by hand), accepted as training-only,
or refused with a message naming the layer, the key and the value."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

torch = pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")

from ctxmem.exceptions import WeightsError  # noqa: E402
from ctxmem.perception.darknet import (  # noqa: E402
    CFG_KEYS,
    MAX_CFG_BYTES,
    DarknetModel,
    parse_cfg,
)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "perception.md"

# one convolution feeding a one-anchor, one-class head: the head's raw tensor is the
# convolution's output (6 = 1 anchor × (5 + 1 class) channels)
HEAD = """
[yolo]
mask = 0
anchors = 4,5
classes=1
num=1
"""


def _net(width: int = 12, height: int = 10, extra: str = "") -> str:
    return f"[net]\nwidth={width}\nheight={height}\nchannels=3\n{extra}\n"


def _conv(extra: str, filters: int = 6, activation: str = "linear") -> str:
    return f"[convolutional]\nfilters={filters}\nactivation={activation}\n{extra}\n"


def _model(cfg: str, seed: int = 0) -> DarknetModel:
    """Build ``cfg`` and give its convolutions random weights (as a .weights file would)."""
    model = DarknetModel(parse_cfg(cfg))
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.conv_layers():
            m.conv.weight.copy_(torch.randn(m.conv.weight.shape, generator=gen))
            m.conv.bias.copy_(torch.randn(m.conv.bias.shape, generator=gen))  # type: ignore[union-attr]
    return model.eval()


def _raw(model: DarknetModel, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    x = torch.rand(1, 3, model.height, model.width, generator=torch.Generator().manual_seed(seed))
    with torch.inference_mode():
        return x[0].numpy().astype(np.float64), model(x)[0][0].numpy().astype(np.float64)


def _weights(model: DarknetModel, layer: int = 0) -> tuple[np.ndarray, np.ndarray]:
    conv = model.conv_layers()[layer].conv
    return conv.weight.detach().numpy().astype(np.float64), conv.bias.detach().numpy()  # type: ignore[union-attr]


def _darknet_conv(
    x: np.ndarray, w: np.ndarray, b: np.ndarray, stride_xy: tuple[int, int], pad: int, dil: int
) -> np.ndarray:
    """Darknet's convolution, transcribed: output size ``(h + 2·pad − size)/stride + 1``,
    samples at ``o·stride − pad·dilation + k·dilation`` (im2col_cpu_ext), zeros outside."""
    sx, sy = stride_xy
    c, h, wd = x.shape
    f, _, size, _ = w.shape
    oh, ow = (h + 2 * pad - size) // sy + 1, (wd + 2 * pad - size) // sx + 1
    out = np.empty((f, oh, ow))
    for oy in range(oh):
        for ox in range(ow):
            patch = np.zeros((c, size, size))
            for ky in range(size):
                for kx in range(size):
                    iy, ix = oy * sy - pad * dil + ky * dil, ox * sx - pad * dil + kx * dil
                    if 0 <= iy < h and 0 <= ix < wd:
                        patch[:, ky, kx] = x[:, iy, ix]
            out[:, oy, ox] = (w * patch).sum(axis=(1, 2, 3)) + b
    return out


def _darknet_blur(x: np.ndarray, kind: int, stride_xy: tuple[int, int]) -> np.ndarray:
    """Darknet's antialiasing layer: a fixed depthwise blur, zero padded, at the stride."""
    if kind == 2:
        k, pad = np.full((2, 2), 0.25), 0
    else:
        k, pad = np.outer([1, 2, 1], [1, 2, 1]) / 16.0, 1
    c = x.shape[0]
    w = np.zeros((c, c, *k.shape))
    for i in range(c):
        w[i, i] = k
    return _darknet_conv(x, w, np.zeros(c), stride_xy, pad, 1)


def _leaky(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, 0.1 * x)


# -- implemented keys, against a hand computation (cv2.dnn ignores these keys) ---------------
@pytest.mark.parametrize(
    ("keys", "stride_xy", "pad", "dil"),
    [
        ("size=3\npad=1\ndilation=2", (1, 1), 1, 2),
        ("size=5\npad=1\ndilation=3", (1, 1), 2, 3),
        ("size=3\npad=1\nstride_x=2\nstride_y=1", (2, 1), 1, 1),
        ("size=3\npadding=0\nstride=2\nstride_y=3", (2, 3), 0, 1),
        ("size=3\npad=1\nstride=3\nstride_x=1\ndilation=2", (1, 3), 1, 2),
        ("size=1\ndilation=4\nstride=2", (2, 2), 0, 1),  # darknet: a 1×1 kernel is not dilated
    ],
)
def test_dilation_and_strides_match_darknet(
    keys: str, stride_xy: tuple[int, int], pad: int, dil: int
) -> None:
    model = _model(_net(extra="") + _conv(keys) + HEAD)
    x, got = _raw(model)
    want = _darknet_conv(x, *_weights(model), stride_xy, pad, dil)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("kind", [1, 2])
@pytest.mark.parametrize("stride_xy", [(1, 1), (2, 2), (2, 1)])
def test_antialiasing_blurs_after_the_activation(kind: int, stride_xy: tuple[int, int]) -> None:
    sx, sy = stride_xy
    keys = f"size=3\npad=1\nstride_x={sx}\nstride_y={sy}\nantialiasing={kind}"
    model = _model(_net() + _conv(keys, activation="leaky") + HEAD)
    x, got = _raw(model)
    host = _leaky(_darknet_conv(x, *_weights(model), (1, 1), 1, 1))  # stride 1 in the host
    want = _darknet_blur(host, kind, stride_xy)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    assert len(model.state_dict()) == 2  # the blur is fixed: no weights in the file


def test_maxpool_strides_and_upsample_scale() -> None:
    cfg = (
        _net(12, 10)
        + _conv("size=1")
        + "[maxpool]\nsize=3\nstride_x=2\nstride_y=1\n"
        + "[upsample]\nstride=2\nscale=0.5\n"
        + HEAD
    )
    model = _model(cfg)
    x, got = _raw(model)
    conv = _darknet_conv(x, *_weights(model), (1, 1), 0, 1)
    c, h, w = conv.shape  # darknet: pad (size − 1) = 2, one before, one after; −FLT_MAX
    padded = np.full((c, h + 2, w + 2), -np.inf)
    padded[:, 1:-1, 1:-1] = conv
    oh, ow = (h + 2 - 3) // 1 + 1, (w + 2 - 3) // 2 + 1
    pooled = np.array(
        [
            [padded[:, i : i + 3, 2 * j : 2 * j + 3].max(axis=(1, 2)) for j in range(ow)]
            for i in range(oh)
        ]
    ).transpose(2, 0, 1)
    want = 0.5 * pooled.repeat(2, axis=1).repeat(2, axis=2)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


# -- the key table -----------------------------------------------------------------------
BASE = {
    "net": _net(),
    "convolutional": _conv("size=3\npad=1"),
    "maxpool": "[maxpool]\nsize=2\nstride=1\n",
    "route": "[route]\nlayers=-1\n",
    "shortcut": "[shortcut]\nfrom=-2\n",
    "upsample": "[upsample]\nstride=1\n",
    "reorg": "[reorg]\nstride=1\n",
    "dropout": "[dropout]\n",
    "region": "[region]\nanchors=1,1\nclasses=1\nnum=1\nsoftmax=1\n",
    "yolo": HEAD.strip() + "\n",
}


def _cfg_with(kind: str, extra: str) -> tuple[str, int]:
    """A small detector whose only [kind] section gets ``extra``; returns (cfg, layer index)."""
    head = "yolo"
    if kind == "region":
        head = "region"
    body = [_conv("size=3\npad=1")]  # layer 0
    if kind == "shortcut":
        body.append(_conv("size=3\npad=1"))
    if kind in ("net", "convolutional"):
        index = 0
    elif kind in ("yolo", "region"):
        index = len(body)
    else:
        body.append(BASE[kind])
        index = len(body) - 1
    sections = []
    for i, text in enumerate(body):
        sections.append(
            text + extra if i == index and kind not in ("net", "yolo", "region") else text
        )
    tail = BASE[head] + (extra if kind == head else "")
    net = _net() + (extra if kind == "net" else "")
    return net + "".join(sections) + tail, index


def _pairs(attribute: str) -> list[tuple[str, str]]:
    return sorted(
        (kind, key) for kind, spec in CFG_KEYS.items() for key in getattr(spec, attribute)
    )


@pytest.mark.parametrize(("kind", "key"), _pairs("no_effect"))
def test_training_keys_are_accepted_and_change_nothing(kind: str, key: str) -> None:
    base, _ = _cfg_with(kind, "")
    cfg, _ = _cfg_with(kind, f"{key}=7\n")
    _, want = _raw(_model(base))
    _, got = _raw(_model(cfg))
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(("kind", "key"), [(k, key) for k, key in _pairs("default_only")])
def test_unimplemented_keys_are_refused_unless_default(kind: str, key: str) -> None:
    default = CFG_KEYS[kind].default_only[key]
    if default is not None:
        _model(_cfg_with(kind, f"{key}={default}\n")[0])  # the default is fine
    cfg, index = _cfg_with(kind, f"{key}=7\n")
    with pytest.raises(WeightsError) as info:
        DarknetModel(parse_cfg(cfg, "my.cfg"), "my.cfg")
    message = str(info.value)
    assert f"'{key}'" in message and "'7'" in message and "my.cfg" in message
    assert f"layer {index} [{kind}]" in message


def test_every_implemented_key_is_documented() -> None:
    text = DOCS.read_text(encoding="utf-8")
    section = text[text.index("### Darknet YOLO") : text.index("### ONNX YOLO")]
    for kind, key in _pairs("implemented"):
        assert f"`{key}`" in section, f"[{kind}] {key} is implemented but not documented"


known = {key for spec in CFG_KEYS.values() for key in spec.known()}


@given(
    st.sampled_from(sorted(BASE)),
    st.from_regex(r"[a-z][a-z_]{1,14}", fullmatch=True).filter(lambda k: k not in known),
)
def test_unknown_keys_are_refused_by_name(kind: str, key: str) -> None:
    cfg, index = _cfg_with(kind, f"{key}=1\n")
    with pytest.raises(WeightsError, match=re.escape(f"{key!r}")) as info:
        DarknetModel(parse_cfg(cfg))
    where = "[net]" if kind == "net" else f"layer {index} [{kind}]"
    assert where in str(info.value)


def test_a_misspelt_key_gets_a_suggestion() -> None:
    with pytest.raises(WeightsError, match="'dilatoin'.*did you mean 'dilation'"):
        DarknetModel(parse_cfg(_cfg_with("convolutional", "dilatoin=2\n")[0]))


# -- values and wiring ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kind", "extra", "match"),
    [
        ("yolo", "new_coords=2", r"'new_coords'.*\[0, 1\].*'2'"),
        ("yolo", "scale_x_y=-1", r"'scale_x_y'.*positive.*'-1'"),
        ("yolo", "scale_x_y=nan", r"'scale_x_y'.*finite"),
        ("convolutional", "dilation=0", r"'dilation'.*\[1, 64\].*'0'"),
        ("convolutional", "stride_x=0", r"'stride_x'.*'0'"),
        ("convolutional", "antialiasing=3", r"'antialiasing'.*\[0, 2\].*'3'"),
        ("convolutional", "batch_normalize=2", r"'batch_normalize'.*'2'"),
        ("convolutional", "groups=4", r"'groups'.*divisor.*'4'"),
        ("shortcut", "activation=tanh", r"'activation'.*layer 2 \[shortcut\].*'tanh'"),
        ("maxpool", "padding=9", r"'padding'.*'9'"),
        ("upsample", "scale=inf", r"'scale'.*finite.*'inf'"),
        ("reorg", "stride=4", r"'stride'.*'4'"),
    ],
)
def test_bad_values_name_layer_key_and_value(kind: str, extra: str, match: str) -> None:
    cfg, _ = _cfg_with(kind, extra + "\n")
    with pytest.raises(WeightsError, match=match):
        DarknetModel(parse_cfg(cfg))


def test_bad_values_other_cases() -> None:
    conv = _conv("size=3\ndilation=2\npadding=0")  # padding 0: darknet's own size is wrong
    with pytest.raises(WeightsError, match=r"'dilation'.*layer 0 \[convolutional\].*'2'"):
        DarknetModel(parse_cfg(_net() + conv + HEAD))
    with pytest.raises(WeightsError, match=r"'activation'.*layer 0 \[convolutional\].*'gelu'"):
        DarknetModel(parse_cfg(_net() + _conv("size=1", activation="gelu") + HEAD))
    with pytest.raises(WeightsError, match=r"'filters'.*an integer.*'6.5'"):
        DarknetModel(parse_cfg(_net() + _conv("size=1").replace("6", "6.5", 1) + HEAD))


def test_grey_networks_fail_at_load(tmp_path: Path) -> None:
    cfg = tmp_path / "grey.cfg"
    cfg.write_text(_net().replace("channels=3", "channels=1") + _conv("size=1") + HEAD)
    with pytest.raises(WeightsError, match=r"'channels'.*\[net\].*grey.cfg.*3.*RGB.*'1'"):
        DarknetModel.from_files(cfg)
    with pytest.raises(WeightsError, match="input width"):
        DarknetModel(parse_cfg("[net]\nheight=8\n" + _conv("size=1") + HEAD))
    with pytest.raises(WeightsError, match=r"'inputs'.*'7'"):
        DarknetModel(parse_cfg(_net(extra="inputs=7") + _conv("size=1") + HEAD))


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("[route]\nlayers=-5\n", r"'layers'.*layer 1 \[route\].*0 to 0 or -1 to -1.*'-5'"),
        ("[route]\nlayers=3\n", r"'layers'.*layer 1 \[route\].*earlier.*'3'"),
        ("[route]\nlayers=-1,x\n", r"'layers'.*integers.*'-1,x'"),
        ("[route]\ngroups=2\n", r"layer 1 \[route\] .*must name the layers"),
        ("[route]\nlayers=-1\ngroups=2\ngroup_id=2\n", r"'group_id'.*\[0, 1\].*'2'"),
        ("[route]\nlayers=-1\ngroups=4\n", r"'groups'.*layer 0's 6 channels.*'4'"),
        ("[shortcut]\nfrom=-9\n", r"'from'.*layer 1 \[shortcut\].*'-9'"),
        ("[shortcut]\nfrom=0\n[shortcut]\nfrom=2\n", r"'from'.*layer 2 \[shortcut\].*'2'"),
        ("[shortcut]\nfrom=-1,-2\n", r"'from'.*one layer.*'-1,-2'"),
        ("[shortcut]\nactivation=linear\n", r"layer 1 \[shortcut\] .*must name the layer"),
        ("[maxpool]\nsize=2\nstride=2\n[shortcut]\nfrom=-2\n", r"'from'.*input shape"),
        ("[lstm]\noutput=4\n", r"layer 1 \[lstm\].*not supported.*\[convolutional\]"),
        ("[net]\nwidth=8\n", r"layer 1 \[net\].*one \[net\] section"),
    ],
)
def test_bad_wiring_names_the_section(body: str, match: str) -> None:
    cfg = _net() + _conv("size=1") + body + _conv("size=1") + HEAD
    with pytest.raises(WeightsError, match=match):
        DarknetModel(parse_cfg(cfg))


def test_layers_cannot_read_heads_or_blurred_convolutions() -> None:
    cfg = _net() + _conv("size=1") + HEAD + "[route]\nlayers=-1\n" + _conv("size=1") + HEAD
    with pytest.raises(WeightsError, match=r"layer 2 \[route\].*\[yolo\]/\[region\] head"):
        DarknetModel(parse_cfg(cfg))
    aa = _conv("size=3\npad=1\nantialiasing=1")
    cfg = _net() + aa + "[route]\nlayers=-1\n" + _conv("size=1") + HEAD
    with pytest.raises(WeightsError, match=r"layer 1 \[route\].*antialiased"):
        DarknetModel(parse_cfg(cfg))


@pytest.mark.parametrize(
    ("head", "match"),
    [
        ("[yolo]\nclasses=1\nnum=1\n", r"must list its anchors"),
        ("[yolo]\nanchors=4,5,6\nclasses=1\n", r"'anchors'.*pairs.*'4,5,6'"),
        ("[yolo]\nanchors=4,5,6,7\nclasses=1\nnum=3\n", r"'num'.*2.*'3'"),
        ("[yolo]\nanchors=4,5\nmask=1\nclasses=1\n", r"'mask'.*0 to 0.*'1'"),
        ("[yolo]\nanchors=4,-5\nclasses=1\n", r"'anchors'.*positive.*'4,-5'"),
        ("[yolo]\nanchors=4,5\nclasses=2\n", r"layer 1 \[yolo\].*7 channels.*has 6"),
        ("[region]\nanchors=4,5\nclasses=1\n", r"'softmax'.*1.*no value.*default 0"),
        ("[region]\nanchors=4,5\nclasses=1\nsoftmax=0\n", r"'softmax'.*'0'"),
        ("[region]\nanchors=4,5\nclasses=1\nsoftmax=1\ncoords=5\n", r"'coords'.*'5'"),
    ],
)
def test_bad_heads_name_the_section(head: str, match: str) -> None:
    with pytest.raises(WeightsError, match=match):
        DarknetModel(parse_cfg(_net() + _conv("size=1") + head))


def test_cfg_text_errors() -> None:
    with pytest.raises(WeightsError, match=r":4: 'size' is given twice.*'1'.*'3'"):
        parse_cfg("[net]\n[maxpool]\nsize=1\nsize=3\n")
    # a training key twice (darknet keeps the first), or one value twice, is harmless
    twice = parse_cfg("[net]\nbatch=1\nbatch=64\n[max]\nsize=2\nsize=2\n")
    assert twice == [("net", {"batch": "1"}), ("max", {"size": "2"})]
    with pytest.raises(WeightsError, match=r":2: expected key=value with both parts"):
        parse_cfg("[net]\nwidth=\n")
    with pytest.raises(WeightsError, match="starts with a \\[net\\]"):
        parse_cfg("# only a comment\n")
    with pytest.raises(WeightsError, match="starts with a \\[net\\]"):
        DarknetModel([("convolutional", {})])
    assert parse_cfg("[network]\nwidth=8\n[conv]\n[max]\n")[1:] == [
        ("conv", {}),
        ("max", {}),
    ]
    model = DarknetModel(parse_cfg("[network]\nwidth=8\nheight=8\n[conv]\nfilters=6\n" + HEAD))
    assert model.kinds == ["convolutional", "yolo"]


def test_sizes_are_bounded(tmp_path: Path) -> None:
    big = tmp_path / "big.cfg"
    big.write_bytes(b"#" * (MAX_CFG_BYTES + 1))
    with pytest.raises(WeightsError, match="more than the"):
        DarknetModel.from_files(big)
    with pytest.raises(WeightsError, match="more than 1073741824 weights"):
        huge = _conv("size=3\npad=1", filters=4096) + _conv("size=63\npad=1", filters=65536)
        DarknetModel(parse_cfg(_net() + huge + HEAD))
    with pytest.raises(WeightsError, match="more than the 268435456 ctxmem allows"):
        DarknetModel(parse_cfg(_net(8192, 8192) + _conv("size=1", filters=16) + HEAD))
    with pytest.raises(WeightsError, match=r"layer 0 \[convolutional\] .*shrinks .* to nothing"):
        DarknetModel(parse_cfg(_net(4, 4) + _conv("size=9") + HEAD))
    with pytest.raises(WeightsError, match=r"'width'.*\[1, 8192\].*'9000'"):
        DarknetModel(parse_cfg(_net(9000, 8) + _conv("size=1") + HEAD))


def test_failed_weight_loads_change_nothing(tmp_path: Path) -> None:
    model = _model(_net() + _conv("size=3\npad=1\nbatch_normalize=1") + HEAD)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    n = model.weights_floats()
    assert n == 6 * 3 * 3 * 3 + 6 * 4
    header = np.array([0, 2, 0], "<i4").tobytes() + np.array([0], "<u8").tobytes()
    cases = {
        "truncated": header + np.ones(n - 1, "<f4").tobytes(),
        "too long": header + np.ones(n + 1, "<f4").tobytes(),
        "NaN": header + np.r_[np.ones(n - 1), np.nan].astype("<f4").tobytes(),
        "header truncated": header[:18],
    }
    for message, content in cases.items():
        path = tmp_path / "bad.weights"
        path.write_bytes(content)
        with pytest.raises(WeightsError, match=message):
            model.load_darknet_weights(path)
        for key, value in model.state_dict().items():
            assert torch.equal(value, before[key])
    with pytest.raises(WeightsError, match="not a file"):
        model.load_darknet_weights(tmp_path)


def test_left_out_keys_take_darknets_defaults() -> None:
    # [maxpool]: stride 1, size = stride, padding = size − 1; [reorg]: stride 1;
    # [convolutional]: size 1, stride 1, no padding, logistic
    cfg = (
        _net(12, 10) + "[convolutional]\nfilters=6\n[maxpool]\nsize=2\n[maxpool]\n[reorg]\n" + HEAD
    )
    model = _model(cfg)
    x, got = _raw(model)
    conv = _darknet_conv(x, *_weights(model), (1, 1), 0, 1)
    conv = 1 / (1 + np.exp(-conv))
    padded = np.pad(conv, ((0, 0), (0, 1), (0, 1)), constant_values=-np.inf)
    want = np.maximum.reduce(
        [padded[:, dy : dy + 10, dx : dx + 12] for dy in (0, 1) for dx in (0, 1)]
    )
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)
