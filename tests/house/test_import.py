"""`import ctxmem` and its core modules load numpy only."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("torch", "cv2", "rospy", "rclpy", "matplotlib", "dask", "distributed", "onnxruntime")


def test_core_import_leaves_optional_dependencies_out() -> None:
    code = (
        "import sys, ctxmem, ctxmem.sustain, ctxmem.encoding, ctxmem.stcm, ctxmem.ltcm, "
        "ctxmem.predict, ctxmem.reasoning, ctxmem.runtime, ctxmem.cli\n"
        "ctxmem.cli.build_parser()\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"
