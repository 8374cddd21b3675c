"""``ctxmem teach-objects DIR``: learn the household's object categories from photos.

``DIR`` holds one sub-folder per category (``DIR/milk/*.jpg``, ``DIR/cereal/*.png``,
...). Every image is embedded by the backbone and its category's mean is
learned; the class means are written to an ``.npz`` that names the backbone, so
a pipeline with another backbone refuses it. Registering this command imports
neither torch nor OpenCV; running it does.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register", "run_teach_objects"]


def register(subparsers: Any) -> None:
    """Add ``teach-objects`` to the ``ctxmem`` command."""
    p = subparsers.add_parser(
        "teach-objects",
        help="learn object categories from a folder of images per category",
        description="Learn the household's object categories (nearest class means of backbone "
        "features) from DIR/<category>/*.jpg and save them.",
    )
    p.add_argument("dir", metavar="DIR", help="folder with one sub-folder of images per category")
    p.add_argument("-o", "--out", default="objects.npz", help="output .npz (default: %(default)s)")
    p.add_argument(
        "--backbone",
        default=None,
        help="backbone name (default: resnet18 with --weights, else efficientnet-lite0)",
    )
    p.add_argument("--weights", default=None, help="backbone state-dict file (e.g. resnet18)")
    p.add_argument("--device", default=None, help="torch device (default: cuda if available)")
    p.add_argument("--metric", choices=("cosine", "euclidean"), default="cosine")
    p.add_argument("--rejection", choices=("distance", "ratio", "none"), default="distance")
    p.add_argument(
        "--append",
        action="store_true",
        help="add to the classes already in --out instead of starting afresh",
    )
    p.set_defaults(func=run_teach_objects)


def run_teach_objects(args: argparse.Namespace) -> int:
    """Run ``teach-objects``; returns the exit status."""
    from pathlib import Path

    from ctxmem.perception.backbone import load_backbone
    from ctxmem.perception.ncm import NearestClassMean
    from ctxmem.perception.pipeline import PerceptionPipeline, teach_from_folder

    backbone = load_backbone(args.backbone, weights=args.weights, device=args.device)
    out = Path(args.out)
    if args.append and out.exists():
        pipeline = PerceptionPipeline.load(out, backbone)
    else:
        classifier = NearestClassMean(metric=args.metric, rejection=args.rejection)
        pipeline = PerceptionPipeline(backbone, classifier=classifier)
    counts = teach_from_folder(pipeline, args.dir)
    pipeline.save(out)
    for label, n in counts.items():
        print(f"{label}: {n} image{'s' if n != 1 else ''}")
    ncm = pipeline.classifier
    theta = ncm.threshold_
    shown = "none" if theta is None else f"{theta:.4g}"
    print(
        f"saved {len(ncm.classes_)} categories ({backbone.identity}, {ncm.params.metric}, "
        f"rejection {ncm.params.rejection} threshold {shown}) to {out}"
    )
    return 0
