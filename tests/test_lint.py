"""The linter holds the project's rules in every test run (make test, what CI runs; make smoke runs it first too):
ruff, pinned in requirements.txt, with the repository's ruff.toml (120 columns, complexity 15, pyflakes)."""
from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUFF = ROOT / ".venv" / "bin" / "ruff"


def test_ruff_finds_nothing_in_the_tree() -> None:
    assert RUFF.exists(), f"{RUFF} missing: make setup installs it (requirements.txt)"
    out = subprocess.run([str(RUFF), "check", "--no-cache", "."], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
