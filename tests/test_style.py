"""The project passes its ruff configuration (pyproject.toml's [tool.ruff]): line length 100,
pycodestyle, pyflakes and isort rules, so style problems show in the test suite, not in review.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_finds_nothing():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, f"ruff check found problems:\n{result.stdout}{result.stderr}"


def test_ruff_reads_the_project_configuration():
    """Guards the test above: ruff must apply pyproject's line length, not its default of 88."""
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "--show-settings",
                             str(ROOT / "contracts" / "__init__.py")],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "line_length = 100" in result.stdout, result.stdout[:2000]
