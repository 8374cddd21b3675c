"""Speed of ctxmem's perception on the CPU: backbones, detector, whole pipeline.

Run:  python benchmarks/bench_perception.py [--repeats 11] [--threads 0] [--device cpu]
      python benchmarks/bench_perception.py --darknet [--rounds 5]   (yolov3-tiny only)

Prints medians (ms, and crops or frames per second). Each group of
measurements runs round-robin (A, B, C, A, B, C, ...) so that a noisy machine
slows all of them alike, and each group holds its own baseline: the bare
network forward on an already-prepared tensor, so the pipeline's own overhead
(preprocessing, cropping, NCM, NMS, letterboxing) shows as the difference.
About two minutes on 2 cores.

``--darknet`` measures the yolov3-tiny forward only: the memory formats (NCHW,
channels-last) and max pools (the explicit −∞ padding ctxmem used before, torch's
padding with ``ceil_mode`` now), at 1 thread and at torch's default; then 1
against 2 threads, idle and beside a busy-looping process, with OpenMP's default
wait policy and with ``OMP_WAIT_POLICY=PASSIVE``. The wait policy is read when
torch is imported, so each of those runs in a fresh process; the rounds go
round-robin and the figure is the median over rounds of each run's median.
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

# before torch is imported (OpenMP reads it then): idle threads sleep; the thread runs below set
# their own policy in fresh processes
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import torch

from ctxmem.perception.backbone import TorchBackbone, load_backbone
from ctxmem.perception.darknet import (
    DarknetDetector,
    DarknetModel,
    _with_padded_pools,
    packaged_yolov3_tiny,
)
from ctxmem.perception.detector import DetectorParams
from ctxmem.perception.pipeline import PerceptionPipeline
from ctxmem.perception.preprocess import IMAGENET_NORMALIZATION, Preprocess
from ctxmem.perception.resnet import ResNet18


def round_robin(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median seconds of each function, measured interleaved after one warm-up each."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    with torch.inference_mode():
        for fn in fns.values():
            fn()
        for _ in range(repeats):
            for k, fn in fns.items():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def show(name: str, seconds: float, items: int, unit: str) -> None:
    print(f"| {name} | {seconds * 1e3:.1f} | {items / seconds:.1f} {unit}/s |")


def embed_chunked(
    backbone: TorchBackbone, crops: list[np.ndarray], max_batch: int | None
) -> object:
    saved, backbone.max_batch = backbone.max_batch, max_batch
    try:
        return backbone.embed(crops)
    finally:
        backbone.max_batch = saved


def bench_backbone(name: str, backbone: TorchBackbone, repeats: int) -> None:
    rng = np.random.default_rng(0)
    nchw = copy.deepcopy(backbone.module).to(memory_format=torch.contiguous_format)  # type: ignore[call-overload]
    nhwc = backbone.module  # TorchBackbone keeps its module channels-last
    for batch in (1, 32):
        sides = rng.integers(80, 300, (batch, 2))
        crops = [rng.integers(0, 256, (int(h), int(w), 3), dtype=np.uint8) for h, w in sides]
        x = torch.randn(batch, 3, 224, 224)
        x_cl = x.contiguous(memory_format=torch.channels_last)
        fns: dict[str, Callable[[], object]] = {
            "forward NCHW": lambda nchw=nchw, x=x: nchw.features(x),
            "forward channels-last": lambda nhwc=nhwc, x_cl=x_cl: nhwc.features(x_cl),
            "embed": lambda crops=crops: embed_chunked(backbone, crops, None),  # one pass
        }
        if batch > 8:
            for k in (4, 8):
                fns[f"embed max_batch={k}"] = lambda crops=crops, k=k: embed_chunked(
                    backbone, crops, k
                )
        m = round_robin(fns, repeats if batch == 1 else max(3, repeats // 3))
        show(f"{name}, batch {batch}: network forward (NCHW)", m["forward NCHW"], batch, "crops")
        show(
            f"{name}, batch {batch}: network forward (channels-last)",
            m["forward channels-last"],
            batch,
            "crops",
        )
        show(
            f"{name}, batch {batch}: `embed(crops)` in one pass (preprocessing + forward)",
            m["embed"],
            batch,
            "crops",
        )
        for k in (4, 8):
            if f"embed max_batch={k}" in m:
                show(
                    f"{name}, batch {batch}: `embed(crops)` in passes of {k} (`max_batch={k}`)",
                    m[f"embed max_batch={k}"],
                    batch,
                    "crops",
                )


def bench_darknet_formats(repeats: int) -> None:
    """yolov3-tiny forward: NCHW vs channels-last, padded pools vs ceil_mode, 1 vs default."""
    cfg, weights, _ = packaged_yolov3_tiny()
    new_cl = DarknetModel.from_files(cfg, weights)  # channels-last by default
    new_nchw = copy.deepcopy(new_cl).use_channels_last(False)
    old_nchw = _with_padded_pools(new_nchw)  # what ctxmem ran before
    old_cl = _with_padded_pools(new_cl)
    x = torch.rand(1, 3, 416, 416)
    default = torch.get_num_threads()
    print("| yolov3-tiny 416×416 forward | threads | median ms | × old NCHW |\n|---|---|---|---|")
    for n in sorted({1, default}):
        torch.set_num_threads(n)
        m = round_robin(
            {
                "NCHW, padded pools (before)": lambda: old_nchw(x),
                "NCHW, ceil_mode pools": lambda: new_nchw(x),
                "channels-last, padded pools": lambda: old_cl(x),
                "channels-last, ceil_mode pools (now)": lambda: new_cl(x),
            },
            repeats,
        )
        base = m["NCHW, padded pools (before)"]
        for k, v in m.items():
            print(f"| {k} | {n} | {v * 1e3:.1f} | {v / base:.2f} |")
    torch.set_num_threads(default)


def darknet_child(threads: int, repeats: int) -> None:
    """In a fresh process: the median ms of the yolov3-tiny forward at ``threads``."""
    torch.set_num_threads(threads)
    cfg, weights, _ = packaged_yolov3_tiny()
    model = DarknetModel.from_files(cfg, weights)
    x = torch.rand(1, 3, 416, 416)
    m = round_robin({"f": lambda: model(x)}, repeats)
    print(f"{m['f'] * 1e3:.3f}")


def bench_darknet_threads(rounds: int, repeats: int) -> None:
    """1 vs 2 threads, idle and beside a busy process, default and PASSIVE wait policy."""
    configs = [
        (policy, busy, n) for policy in (None, "PASSIVE") for busy in (False, True) for n in (1, 2)
    ]
    times: dict[tuple[str | None, bool, int], list[float]] = {c: [] for c in configs}
    for _ in range(rounds):
        for policy, busy, n in configs:
            env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
            if policy:
                env["OMP_WAIT_POLICY"] = policy
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
            try:
                out = subprocess.run(
                    [sys.executable, __file__, "--child", str(n), "--repeats", str(repeats)],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                ).stdout
            finally:
                if hog is not None:
                    hog.kill()
                    hog.wait()
            times[(policy, busy, n)].append(float(out.split()[-1]))
    print(
        "\n| OMP_WAIT_POLICY | beside | 1 thread ms | 2 threads ms | 2 / 1 |\n|---|---|---|---|---|"
    )
    for policy in (None, "PASSIVE"):
        for busy in (False, True):
            one = statistics.median(times[(policy, busy, 1)])
            two = statistics.median(times[(policy, busy, 2)])
            what = "a busy-looping process" if busy else "nothing"
            print(f"| {policy or '(unset)'} | {what} | {one:.1f} | {two:.1f} | {two / one:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--darknet", action="store_true", help="yolov3-tiny speed only")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of the thread runs")
    parser.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    if args.child:
        darknet_child(args.child, args.repeats)
        return
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.darknet:
        print(
            f"torch {torch.__version__}, default {torch.get_num_threads()} threads, "
            f"{platform.machine()}, {os.cpu_count()} CPUs; load average before: "
            f"{os.getloadavg()[0]:.2f}\n"
        )
        bench_darknet_formats(args.repeats)
        bench_darknet_threads(args.rounds, args.repeats)
        print(f"\nload average after: {os.getloadavg()[0]:.2f}")
        return
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, "
        f"{platform.machine()}, device {args.device}\n"
    )
    print(f"load average before: {os.getloadavg()[0]:.2f}\n")
    print("| what | median ms | throughput |\n|---|---|---|")

    torch.manual_seed(0)
    resnet = TorchBackbone(
        ResNet18(),
        name="resnet18",
        identity="resnet18:random",
        feature_dim=512,
        preprocess=Preprocess(256, 224, "center", IMAGENET_NORMALIZATION),
        device=args.device,
    )  # random weights run at the speed of ImageNet ones
    lite0 = load_backbone("efficientnet-lite0", device=args.device)
    assert isinstance(lite0, TorchBackbone)
    bench_backbone("ResNet-18", resnet, args.repeats)
    bench_backbone("EfficientNet-Lite0", lite0, args.repeats)

    try:
        from skimage import data

        frame = np.asarray(data.coffee())
    except ImportError:
        frame = np.random.default_rng(1).integers(0, 256, (400, 600, 3), dtype=np.uint8)
    detector = DarknetDetector.packaged(
        DetectorParams(class_agnostic=True, conf_threshold=0.05), device=args.device
    )
    x416 = torch.rand(1, 3, 416, 416, device=detector.device)
    fns: dict[str, Callable[[], object]] = {
        "yolo forward": lambda: detector.model(x416),
        "detect": lambda: detector.detect(frame),
    }
    crops_per_frame = {}
    for name, backbone in (("ResNet-18", resnet), ("EfficientNet-Lite0", lite0)):
        pipe = PerceptionPipeline(backbone, detector)
        pipe.teach([frame[20:310, 150:430], frame[::-1].copy()], "mug")
        pipe.teach([frame[300:, :200].copy(), frame[:200, 400:].copy()], "table")
        n = len(pipe.crops(frame)[0])
        crops_per_frame[name] = n
        xb = torch.randn(n, 3, 224, 224).contiguous(memory_format=torch.channels_last)
        fns[f"{name} forward"] = lambda b=backbone, xb=xb: b.module.features(xb)
        fns[f"{name} pipeline"] = lambda pipe=pipe: pipe.detect(frame)
    m = round_robin(fns, args.repeats)
    h, w = frame.shape[:2]
    show("yolov3-tiny 416×416: network forward", m["yolo forward"], 1, "frames")
    show(
        f"yolov3-tiny: `detect(frame)` ({w}×{h}, letterbox + decode + NMS)",
        m["detect"],
        1,
        "frames",
    )
    for name, n in crops_per_frame.items():
        base = m["yolo forward"] + m[f"{name} forward"]
        show(f"baseline: yolov3-tiny forward + {name} forward on {n} crops", base, 1, "frames")
        show(
            f"pipeline `detect(frame)` with {name} ({n} crops/frame)",
            m[f"{name} pipeline"],
            1,
            "frames",
        )

    print(f"\nload average after: {os.getloadavg()[0]:.2f} (2 cores: above ~0.5 means contention)")


if __name__ == "__main__":
    main()
