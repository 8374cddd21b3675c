"""A static camera: categories taught from near-identical views, with the real backbone.

Five copies of one photo plus pixel noise (σ = 2) are what a fixed camera gives. Their
held-out distances are almost 0, so a threshold calibrated on them alone would reject the
same object seen 2 px to the side; the floor from the class means keeps it.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch", reason="perception needs torch: pip install 'ctxmem[perception]'")
cv2 = pytest.importorskip("cv2", reason="the enlarged view is resized with OpenCV")
data = pytest.importorskip("skimage.data", reason="the test photos come with scikit-image")

from ctxmem.exceptions import NearDuplicateViewsWarning  # noqa: E402
from ctxmem.perception.backbone import load_backbone  # noqa: E402
from ctxmem.perception.ncm import NearestClassMean  # noqa: E402
from ctxmem.perception.pipeline import PerceptionPipeline  # noqa: E402


def _copies(image: np.ndarray, seed: int, n: int = 5) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [
        np.clip(image + rng.normal(0, 2, image.shape), 0, 255).astype(np.uint8) for _ in range(n)
    ]


@pytest.fixture(scope="module")
def scene() -> dict[str, np.ndarray]:
    coffee = np.asarray(data.coffee())
    cup = coffee[20:310, 150:430]
    h, w = cup.shape[:2]
    dh, dw = round(h * (1 - 1 / 1.1) / 2), round(w * (1 - 1 / 1.1) / 2)
    return {
        "cup": cup,
        "cat": np.asarray(data.chelsea()),
        "shifted": np.ascontiguousarray(coffee[22:312, 152:432]),  # 2 px right and down
        "enlarged": cv2.resize(cup[dh : h - dh, dw : w - dw], (w, h)),  # 10% larger
        "flipped": np.ascontiguousarray(cup[:, ::-1]),
        "astronaut": np.asarray(data.astronaut()),
        "rocket": np.asarray(data.rocket()),
    }


@pytest.fixture(scope="module")
def backbone():  # type: ignore[no-untyped-def]
    return load_backbone(device="cpu")


def _pipeline(backbone, scene, **ncm: float) -> PerceptionPipeline:  # type: ignore[no-untyped-def]
    pipe = PerceptionPipeline(backbone, classifier=NearestClassMean(**ncm))  # type: ignore[arg-type]
    with pytest.warns(NearDuplicateViewsWarning) as caught:
        pipe.teach(_copies(scene["cup"], 0), "mug")
        pipe.teach(_copies(scene["cat"], 1), "cat")
    assert {str(w.message).split("'")[1] for w in caught} == {"mug", "cat"}
    return pipe


@pytest.mark.parametrize("metric", ["cosine", "euclidean"])
def test_a_view_shifted_enlarged_or_flipped_is_still_named(backbone, scene, metric: str) -> None:  # type: ignore[no-untyped-def]
    pipe = _pipeline(backbone, scene, metric=metric)
    ncm = pipe.classifier
    assert ncm.threshold_ is not None and ncm.thresholds_ is not None
    assert ncm.thresholds_.min() > 3 * ncm.threshold_  # the floor, not calibration, decides
    for view in ("shifted", "enlarged", "flipped", "cup"):
        assert [d.label for d in pipe.detect(scene[view])] == ["mug"], view
    for clutter in ("astronaut", "rocket"):
        assert pipe.detect(scene[clutter]) == [], clutter  # rejected as unknown


def test_without_the_floor_the_same_views_are_unknown(backbone, scene) -> None:  # type: ignore[no-untyped-def]
    pipe = _pipeline(backbone, scene, gap_floor=0.0)
    for view in ("shifted", "enlarged", "flipped"):
        assert pipe.detect(scene[view]) == [], view
