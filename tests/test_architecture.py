"""The one-way architecture (STYLE.md) holds: import-linter's contracts in pyproject.toml."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_import_contracts_hold():
    # The lint-imports installed beside this interpreter (the project's venv), not whatever
    # another Python on PATH provides.
    beside = Path(sys.executable).parent / "lint-imports"
    exe = str(beside) if beside.exists() else shutil.which("lint-imports")
    assert exe, "import-linter is not installed (it is a test dependency)"
    env = dict(os.environ, PYTHONPATH=str(REPO / "backend"))
    result = subprocess.run([exe, "--no-cache"], cwd=REPO, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
