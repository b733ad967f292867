"""agri-uav bench peer: its venv made once per requirements, the peer's JSON read back, a failed run a clear error
(the PyFlyt run itself is `make bench-peer`: it installs the peer, which make test does not)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from agri_uav import peer_bench


def _fake_python(path: Path, body: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"#!{sys.executable}\n{body}\n")
    path.chmod(0o755)
    return path


def test_a_venv_with_the_stamp_of_its_requirements_is_used_as_it_is(tmp_path: Path) -> None:
    requirements = tmp_path / "requirements-peer.txt"
    requirements.write_text("PyFlyt==0.29.0\n")
    venv = tmp_path / "venv"
    python = _fake_python(venv / "bin" / "python3", "import sys; sys.exit(7)")  # pip through it would fail
    with pytest.raises(peer_bench.PeerError, match="pip install"):
        peer_bench.ensure_peer_venv(venv, requirements)  # no stamp: it installs, and says why it failed
    digest = peer_bench.hashlib.sha256(requirements.read_bytes()).hexdigest()[:16]
    (venv / f".requirements-{digest}").touch()
    assert peer_bench.ensure_peer_venv(venv, requirements) == python


def test_the_peer_figures_come_from_its_json_line_and_a_failure_says_so(tmp_path: Path) -> None:
    good = _fake_python(tmp_path / "good", 'print("pybullet build time: x")\n'
                                           'print(\'{"sim_s": 30.0, "wall_s": 3.0, "rtf": 10.0}\')')
    assert peer_bench.measure_peer(good, 30.0)["rtf"] == 10.0
    bad = _fake_python(tmp_path / "bad", 'import sys; print("no PyFlyt", file=sys.stderr); sys.exit(1)')
    with pytest.raises(peer_bench.PeerError, match="exit 1.*no PyFlyt"):
        peer_bench.measure_peer(bad, 30.0)
