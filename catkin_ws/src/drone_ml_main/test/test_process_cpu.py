"""process_cpu: the per-process CPU table of `agri_uav/sim_rtf.py` and of a mission summary (which process a run's
time goes to).

Naming is checked on recorded command lines; the process-tree reading on this test's own tree, with a
multiprocessing child that burns CPU as the simulator's render child does.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import time

import pytest

from drone_ml_main import process_cpu


@pytest.mark.parametrize("argv, name", [
    (["/venv/bin/python3", "/ws/devel/lib/uav_sim_bridge/sim_node.py", "__name:=uav_sim_bridge", "__log:=x"],
     "uav_sim_bridge"),
    (["/usr/lib/rosout/rosout", "__name:=rosout"], "rosout"),
    (["/usr/bin/python3", "/usr/bin/rosmaster", "--core", "-p", "11311"], "rosmaster"),
    (["/usr/bin/python3", "-B", "-c", "spawn_main()"], "spawn_main()"),
    (["roslaunch"], "roslaunch"),
    (["/venv/bin/python3", "-m", "drone_ml_main.launch_events", "-p", "20001", "pkg", "x.launch"],
     "roslaunch (launch_events)"),
    ([], "?"),
])
def test_process_name_prefers_the_ros_node_name(argv, name: str) -> None:
    assert process_cpu.process_name(argv) == name


def _burn(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_tree_cpu_reads_this_process_and_names_its_multiprocessing_child() -> None:
    me = os.getpid()
    ctx = mp.get_context("spawn")  # as the render worker starts its child
    child = ctx.Process(target=_burn, args=(0.3,))
    child.start()
    try:
        deadline = time.monotonic() + 30.0
        table = {}
        while time.monotonic() < deadline:
            table = process_cpu.tree_cpu(me)
            child_name = next((n for n in table if n.endswith(" child")), None)
            if child_name is not None and table[child_name] >= 0.2:
                break
            time.sleep(0.05)
        own = process_cpu.process_name(open(f"/proc/{me}/cmdline", "rb").read().decode().split("\0"))
        assert own in table and table[own] > 0, table
        assert f"{own} child" in table and table[f"{own} child"] >= 0.2, table
    finally:
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
    assert process_cpu.tree_cpu(-5) == {}, "a process that does not exist has no tree"


def test_ms_per_sim_s_and_the_cpu_bound() -> None:
    before = {"sim": 1.0, "render": 2.0, "gone": 5.0}
    after = {"sim": 1.5, "render": 3.0, "new": 0.25}
    share = process_cpu.ms_per_sim_s(before, after, sim_s=10.0)
    assert share == {"render": 100.0, "sim": 50.0, "new": 25.0}, share
    assert list(share) == ["render", "sim", "new"], "largest first"
    # 175 ms of CPU per simulated second on 2 cores: at most 2000 / 175 = 11.43 x real time
    assert process_cpu.cpu_bound_rtf(share.values(), cores=2) == pytest.approx(11.43)
    with pytest.raises(ValueError, match="simulated interval"):
        process_cpu.ms_per_sim_s(before, after, sim_s=0.0)
    with pytest.raises(ValueError, match="positive"):
        process_cpu.cpu_bound_rtf([], cores=2)


def test_launch_root_is_a_roslaunch_parent_only() -> None:
    # pytest was not started by roslaunch: no launch to read, rather than the shell's other children
    assert process_cpu.launch_root() is None
    assert process_cpu.launch_root(-5) is None, "a process that does not exist has no launch"
