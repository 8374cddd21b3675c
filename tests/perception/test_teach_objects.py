"""``ctxmem teach-objects``: nested folders, and every bad input refused before any work."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import numpy as np
import pytest
from tests.fresh_python import run_python

from ctxmem.cli import main

cv2 = pytest.importorskip("cv2", reason="teaching from files reads them with OpenCV")
has_torch = importlib.util.find_spec("torch") is not None
torch_needed = pytest.mark.skipif(not has_torch, reason="needs torch")

RED, BLUE, GREEN = (220, 20, 20), (20, 20, 220), (20, 220, 20)


def _photo(colour: tuple[int, int, int], seed: int, size: int = 40) -> np.ndarray:
    rng = np.random.default_rng(seed)
    image = np.clip(np.array(colour) + rng.integers(-40, 41, (size, size, 3)), 0, 255)
    return image.astype(np.uint8)


def _folder(root: Path, colours: dict[str, tuple[int, int, int]], nested: bool = False) -> Path:
    for label, colour in colours.items():
        (root / label).mkdir(parents=True)
        for s in range(3):
            cv2.imwrite(str(root / label / f"{s}.png"), _photo(colour, s)[:, :, ::-1])
        if nested:
            (root / label / "shelf" / "top").mkdir(parents=True)
            cv2.imwrite(
                str(root / label / "shelf" / "top" / "9.jpg"), _photo(colour, 9)[:, :, ::-1]
            )
    return root


@pytest.fixture
def no_backbone(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make loading a backbone fail the test: the error must come before it."""
    if not has_torch:
        return

    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("the backbone was loaded before the input was checked")

    monkeypatch.setattr("ctxmem.perception.backbone.load_backbone", forbidden)


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str], match: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    return err


@torch_needed
def test_nested_folders_are_taught_as_their_top_level_category(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = _folder(tmp_path / "objects", {"red": RED, "blue": BLUE}, nested=True)
    out = tmp_path / "objects.npz"
    assert main(["teach-objects", str(root), "-o", str(out), "--device", "cpu"]) == 0
    printed = capsys.readouterr().out
    assert "red: 4 images, threshold" in printed and "blue: 4 images" in printed
    more = _folder(tmp_path / "more", {"green": GREEN})
    argv = ["teach-objects", str(more), "-o", str(out), "--device", "cpu", "--append"]
    assert main(argv) == 0
    assert "saved 3 categories" in capsys.readouterr().out
    from ctxmem.perception.ncm import load_classifier

    ncm, identity = load_classifier(out)
    assert ncm.classes_ == ["blue", "red", "green"] and identity.startswith("efficientnet")
    assert ncm.counts_.tolist() == [4, 4, 3]


def test_output_paths_are_checked_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None
) -> None:
    root = _folder(tmp_path / "objects", {"red": RED})
    _fails(
        ["teach-objects", str(root), "-o", str(tmp_path / "no" / "o.npz")],
        capsys,
        "existing folder",
    )
    _fails(["teach-objects", str(root), "-o", str(root)], capsys, "not a folder")


def test_append_onto_something_else_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None
) -> None:
    root = _folder(tmp_path / "objects", {"red": RED})
    text = tmp_path / "notes.txt"
    text.write_text("milk, eggs")
    argv = ["teach-objects", str(root), "--append", "-o"]
    _fails([*argv, str(text)], capsys, "is not a classifier file")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04" + b"\x00" * 50)
    _fails([*argv, str(corrupt)], capsys, "not a readable classifier file")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    _fails([*argv, str(other)], capsys, "not a readable classifier file")
    assert text.read_text() == "milk, eggs"  # nothing was written


def test_append_keeps_the_file_metric(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None
) -> None:
    from ctxmem.perception.ncm import NearestClassMean, save_classifier

    ncm = NearestClassMean(metric="euclidean")
    ncm.learn_one(np.ones(3), "milk")
    out = save_classifier(tmp_path / "objects.npz", ncm, "b")
    root = _folder(tmp_path / "objects", {"red": RED})
    argv = ["teach-objects", str(root), "--append", "-o", str(out), "--metric", "cosine"]
    _fails(argv, capsys, "'euclidean', as in the file --append adds to")


@pytest.mark.parametrize(
    ("layout", "match"),
    [
        ("missing", "existing folder"),
        ("loose", "belong to no category"),
        ("empty_category", "holds none"),
        ("not_an_image", "These are not: 'red/0.png'"),
    ],
)
def test_the_folder_is_checked_before_the_backbone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None, layout: str, match: str
) -> None:
    root = tmp_path / "objects"
    if layout != "missing":
        _folder(root, {"red": RED, "blue": BLUE})
    if layout == "loose":
        cv2.imwrite(str(root / "photo.png"), _photo(RED, 0))
    if layout == "empty_category":
        (root / "cereal").mkdir()
    if layout == "not_an_image":
        (root / "red" / "0.png").write_text("not a PNG")
    out = tmp_path / "objects.npz"
    err = _fails(["teach-objects", str(root), "-o", str(out)], capsys, match)
    assert "The 'DIR' argument" in err
    assert not out.exists()


def test_missing_weights_are_refused_before_the_backbone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None
) -> None:
    root = _folder(tmp_path / "objects", {"red": RED})
    argv = ["teach-objects", str(root), "--weights", str(tmp_path / "resnet18.pth")]
    _fails(argv, capsys, "The '--weights' option must be an existing file")


@torch_needed
@pytest.mark.parametrize("device", ["cuda", "cuda:7", "gpu", "meta"])
def test_a_device_this_machine_lacks_is_refused_before_the_backbone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_backbone: None, device: str
) -> None:
    import torch

    if device.startswith("cuda") and torch.cuda.device_count() > 7:
        pytest.skip("this machine has that GPU")
    if device == "cuda" and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    root = _folder(tmp_path / "objects", {"red": RED})
    err = _fails(["teach-objects", str(root), "--device", device], capsys, "The '--device' option")
    assert repr(device) in err


@torch_needed
def test_a_truncated_image_is_named_and_the_old_file_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = _folder(tmp_path / "objects", {"red": RED, "blue": BLUE})
    out = tmp_path / "objects.npz"
    out.write_bytes(b"an earlier file")
    _, png = cv2.imencode(".png", _photo(RED, 5))
    (root / "red" / "cut.png").write_bytes(png.tobytes()[:60])
    _fails(["teach-objects", str(root), "-o", str(out), "--device", "cpu"], capsys, "red/cut.png")
    assert out.read_bytes() == b"an earlier file"


def _without(module: str, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    root = _folder(tmp_path / "objects", {"red": RED})
    code = (
        "from ctxmem.cli import main\n"
        f"sys.exit(main(['teach-objects', {str(root)!r}, '-o', {str(tmp_path / 'o.npz')!r}]))\n"
    )
    return run_python(code, blocked=[module])


@pytest.mark.parametrize("module", ["torch", "cv2"])
def test_a_core_only_install_is_told_what_to_install(tmp_path: Path, module: str) -> None:
    done = _without(module, tmp_path)
    assert done.returncode == 2, done.stderr
    assert f"{module!r} is needed" in done.stderr
    assert "pip install 'ctxmem[perception]'" in done.stderr
    assert "Traceback" not in done.stderr
