"""``ctxmem teach-objects DIR``: learn the household's object categories from photos.

``DIR`` holds one folder per category (``DIR/milk/*.jpg``, ``DIR/cereal/*.png``,
...); images in folders nested inside a category folder belong to that category
(``DIR/milk/fridge/1.jpg`` is a "milk" photo). Every image is embedded by the
backbone and its category's mean is learned; the class means are written to an
``.npz`` that names the backbone, so a pipeline with another backbone refuses it.

Everything that can be checked cheaply is checked before the network is loaded:
the output path, the ``--append`` file, the folder's layout, every file's image
signature, the device, and that torch and OpenCV are installed. Registering
this command imports neither torch nor OpenCV; running it does.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from ctxmem._validation import must
from ctxmem.cli.options import add_command
from ctxmem.exceptions import (
    ValidationError,
)

__all__ = ["register", "run_teach_objects"]

_OWNER = "ctxmem teach-objects"
_DEFAULT_METRIC, _DEFAULT_REJECTION = "cosine", "distance"


def register(subparsers: Any) -> None:
    """Add ``teach-objects`` to the ``ctxmem`` command."""
    p = add_command(subparsers, "teach-objects", run_teach_objects)
    p.add_argument(
        "dir",
        metavar="DIR",
        help="folder with one sub-folder of images per category (nested folders included)",
    )
    p.add_argument(
        "-o",
        "--out",
        default="objects.npz",
        help="output .npz, replaced if it exists; its folder must exist (default: %(default)s)",
    )
    p.add_argument(
        "--backbone",
        default=None,
        help="backbone name (default: resnet18 with --weights, else efficientnet-lite0)",
    )
    p.add_argument("--weights", default=None, help="backbone state-dict file (e.g. resnet18)")
    p.add_argument(
        "--device",
        default=None,
        help="cpu, cuda, cuda:N or mps (default: cuda if torch sees one, else cpu)",
    )
    p.add_argument(
        "--metric", choices=("cosine", "euclidean"), default=None, help="default: cosine"
    )
    p.add_argument(
        "--rejection", choices=("distance", "ratio", "none"), default=None, help="default: distance"
    )
    p.add_argument(
        "--append",
        action="store_true",
        help="add to the categories already in --out (a new file if it does not exist)",
    )


def _check_out(out: Path) -> None:
    """Refuse an output that cannot be written, before any work."""
    if out.is_dir():
        raise ValidationError(must("--out", _OWNER, "a file path, not a folder", str(out)))
    folder = out.parent
    if not folder.is_dir():
        raise ValidationError(must("--out", _OWNER, "a file in an existing folder", str(out)))
    if not os.access(folder, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise ValidationError(must("--out", _OWNER, "a file you may write", str(out)))


def run_teach_objects(args: argparse.Namespace) -> int:
    """Learn object categories from a folder of images per category.

    Learn the household's object categories (nearest class means of backbone features) from
    DIR/<category>/**/*.jpg and save them.

    Raises
    ------
    ValidationError
        A bad ``--out``, folder layout, image file, ``--device``, or ``--metric`` /
        ``--rejection`` that differ from the ``--append`` file's.
    WeightsError
        An ``--append`` file that is not a classifier file, or was made with another backbone.
    MissingDependencyError
        torch or OpenCV is not installed (``pip install 'ctxmem[perception]'``).
    """
    from ctxmem._optional import require
    from ctxmem.perception.folders import check_image_files, find_category_images
    from ctxmem.perception.ncm import NearestClassMean, load_classifier

    out = Path(args.out)
    _check_out(out)
    previous: NearestClassMean | None = None
    if args.append and out.exists():
        previous, _ = load_classifier(out)  # a WeightsError for a non-npz or corrupt file
        for flag, given, saved in (
            ("--metric", args.metric, previous.params.metric),
            ("--rejection", args.rejection, previous.params.rejection),
        ):
            if given is not None and given != saved:
                raise ValidationError(
                    must(flag, _OWNER, f"{saved!r}, as in the file --append adds to", given)
                )
    unknown = previous.params.unknown_label if previous is not None else "unknown"
    plan = find_category_images(args.dir, unknown_label=unknown, name="DIR", owner=_OWNER)
    check_image_files(plan, args.dir, name="DIR", owner=_OWNER)  # OpenCV reads signatures only
    if args.weights is not None and not Path(args.weights).is_file():
        raise ValidationError(must("--weights", _OWNER, "an existing file", args.weights))
    require("torch", "perception")

    from ctxmem.perception.backbone import load_backbone, resolve_device
    from ctxmem.perception.pipeline import PerceptionPipeline, teach_from_folder

    device = resolve_device(args.device, owner=_OWNER)
    backbone = load_backbone(args.backbone, weights=args.weights, device=device)
    if previous is not None:
        classifier, _ = load_classifier(out, backbone.identity)  # refuses another backbone
    else:
        classifier = NearestClassMean(
            metric=args.metric or _DEFAULT_METRIC, rejection=args.rejection or _DEFAULT_REJECTION
        )
    pipeline = PerceptionPipeline(backbone, classifier=classifier)
    counts = teach_from_folder(pipeline, args.dir)
    pipeline.save(out)
    ncm = pipeline.classifier
    thresholds = ncm.thresholds_
    for label, n in counts.items():
        shown = (
            "" if thresholds is None else f", threshold {thresholds[ncm.classes_.index(label)]:.3g}"
        )
        print(f"{label}: {n} image{'s' if n != 1 else ''}{shown}")
    rule = "nothing rejected" if thresholds is None else f"rejection {ncm.params.rejection}"
    print(
        f"saved {len(ncm.classes_)} categories ({backbone.identity}, {ncm.params.metric}, "
        f"{rule}) to {out}"
    )
    return 0
