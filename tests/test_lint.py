"""The code passes ruff's checks (pyproject.toml's [tool.ruff.lint]): part of the test run.

The rules are pyflakes (unused names, undefined names), pycodestyle, flake8-bugbear,
pylint's errors and numpydoc docstrings (pydocstyle's numpy convention).
"""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_check_passes():
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a source checkout (no pyproject.toml beside tests/)")
    pytest.importorskip("ruff", reason="ruff is in the test extra: pip install -e '.[test]'")
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache",
                           "--output-format", "concise", "src", "tests", "benchmarks",
                           "examples"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
