"""Finding a teaching folder's categories and images, without torch (and OpenCV only to sniff).

``ctxmem teach-objects`` checks the folder with these before it loads a network,
so a wrong folder fails in milliseconds, even on an install without torch.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from ctxmem._optional import require
from ctxmem._validation import must
from ctxmem.exceptions import ValidationError

__all__ = ["IMAGE_EXTENSIONS", "check_image_files", "find_category_images"]

#: File suffixes (any case) that teaching reads.
IMAGE_EXTENSIONS: tuple[str, ...] = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")


def _shown(paths: Sequence[Path], base: Path, limit: int = 5) -> str:
    names = ", ".join(repr(str(f.relative_to(base))) for f in paths[:limit])
    more = len(paths) - limit
    return names + (f" and {more} more" if more > 0 else "")


def find_category_images(
    root: str | Path,
    extensions: Sequence[str] = IMAGE_EXTENSIONS,
    *,
    unknown_label: str = "unknown",
    name: str = "root",
    owner: str = "teach_from_folder",
) -> dict[str, list[Path]]:
    """The image files of each category under ``root``, found without reading any image.

    A category is a folder directly under ``root``; its images are the files
    with one of ``extensions`` (any case) in it **and in every folder nested
    inside it** (``root/milk/fridge/1.jpg`` is a "milk" image). Names starting
    with ``.`` (hidden files and folders) are skipped; symbolic links to folders
    are not followed. Categories and files are in sorted order. ``name`` and
    ``owner`` are the argument and the caller named in error messages.

    Raises
    ------
    ValidationError
        If ``root`` is not a folder; holds no category folder; holds image files
        directly (they would belong to no category); has a category folder with
        no image (the files of other types are named); or has a category named
        ``unknown_label``.
    """
    base = Path(root)
    if not base.is_dir():
        raise ValidationError(must(name, owner, "an existing folder", str(base)))
    suffixes = {e.lower() for e in extensions}
    entries = sorted(p for p in base.iterdir() if not p.name.startswith("."))
    loose = [p for p in entries if p.is_file() and p.suffix.lower() in suffixes]
    if loose:
        raise ValidationError(
            must(
                name,
                owner,
                "a folder with one sub-folder of images per category (images directly in it "
                "belong to no category: move them into a folder named after their category)",
                str(base),
            )
            + f" It holds {_shown(loose, base)}."
        )
    folders = [p for p in entries if p.is_dir()]
    if not folders:
        raise ValidationError(
            must(name, owner, "a folder with one sub-folder of images per category", str(base))
        )
    plan: dict[str, list[Path]] = {}
    for folder in folders:
        files: list[Path] = []
        others: list[Path] = []
        for here, dirs, names in os.walk(folder):
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
            for entry in names:
                if entry.startswith("."):
                    continue
                f = Path(here) / entry
                (files if f.suffix.lower() in suffixes else others).append(f)
        if not files:
            extra = f" (it holds only {_shown(sorted(others), base)})" if others else ""
            raise ValidationError(
                must(name, owner, "a folder whose every category folder holds images", str(base))
                + f" The folder {folder.name!r} holds none{extra}; image files end in "
                + ", ".join(sorted(suffixes))
                + "."
            )
        plan[folder.name] = sorted(files)
    if unknown_label in plan:
        raise ValidationError(
            must(name, owner, f"free of a category named {unknown_label!r}", str(base))
        )
    return plan


def check_image_files(
    plan: Mapping[str, Sequence[Path]],
    root: str | Path,
    *,
    name: str = "root",
    owner: str = "teach_from_folder",
) -> None:
    """Check that every file of ``plan`` starts like an image OpenCV decodes (no decoding).

    Raises
    ------
    ValidationError
        Naming the files that are not images (up to five, then a count).
    MissingDependencyError
        If OpenCV is not installed.
    """
    cv2 = require("cv2", "perception")
    base = Path(root)
    not_images = [f for files in plan.values() for f in files if not cv2.haveImageReader(str(f))]
    if not_images:
        raise ValidationError(
            must(name, owner, "a folder of image files OpenCV can read", str(base))
            + f" These are not: {_shown(not_images, base)}."
        )
