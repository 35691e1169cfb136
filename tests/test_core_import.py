"""``import armjog`` stays light: numpy only, no compiler, CAS, plotting or web stack."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "llvmlite", "sympy", "scipy", "matplotlib", "fastapi", "uvicorn", "pydantic")


def loaded_after(code: str) -> list[str]:
    """Heavy top-level modules present in a fresh interpreter after running ``code``."""
    probe = (
        code
        + "\nimport json, sys\nprint(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout
    return [m for m in json.loads(out.splitlines()[-1]) if m in HEAVY]


def test_import_armjog_imports_no_heavy_module() -> None:
    assert loaded_after("import armjog") == []


def test_scalar_and_small_batch_calls_import_no_heavy_module() -> None:
    code = (
        "import numpy as np, armjog\n"
        "arm = armjog.TwoLinkArm(0.2, 0.15)\n"
        "arm.joint_rates(0.5, 1.0, 0.1, 0.0, max_rate=1.0)\n"
        "arm.joint_rates(np.zeros(100), np.ones(100), 0.1, 0.0).status\n"
    )
    assert loaded_after(code) == []


def test_the_probe_sees_imports() -> None:
    """The probe itself works: a large batch (the compiled path) does import numba."""
    pytest.importorskip("numba")
    code = (
        "import numpy as np, armjog\n"
        "armjog.TwoLinkArm(0.2, 0.15).joint_rates(np.zeros(5000), np.ones(5000), 0.1, 0.0)\n"
    )
    assert "numba" in loaded_after(code)
