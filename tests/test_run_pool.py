"""Runs side by side (agri_uav/run_pool.py): same results whatever the workers or engine, a failed run never stops the
others, bad settings are refused before anything starts."""
from __future__ import annotations

from pathlib import Path

import pytest

from agri_uav import benchmark_missions, goldens, run_pool
from agri_uav import mission as mission_tool


def _square(x: int) -> dict:
    return {"success": True, "value": x * x}


def _crash(x: int) -> dict:
    raise RuntimeError(f"run {x} crashed")


def _nothing(x: int) -> None:
    return None


def _runs() -> list:
    return [run_pool.Run("a", _square, (2,)), run_pool.Run("b", _crash, (1,)), run_pool.Run("c", _nothing, (0,)),
            run_pool.Run("d", _square, (3,))]


def _check(results: list) -> None:
    assert [r.get("value") for r in results] == [4, None, None, 9], results
    assert results[1]["success"] is False and "RuntimeError: run 1 crashed" in results[1]["failed_run"]
    assert results[2]["success"] is False and "no summary" in results[2]["failed_run"]


def test_local_pool_keeps_order_and_reports_failed_runs() -> None:
    for workers in (1, 3):
        _check(run_pool.RunPool(workers).map(_runs()))


def test_bad_settings_are_refused_before_anything_starts(capsys: pytest.CaptureFixture) -> None:
    for workers in (0, -2):
        with pytest.raises(run_pool.PoolError, match="WORKERS must be a positive integer"):
            run_pool.RunPool(workers)
    bench = benchmark_missions
    with pytest.raises(SystemExit):
        bench.parse(["--n", "2", "--workers", "0"])
    assert "WORKERS must be a positive integer" in capsys.readouterr().err


def test_every_mission_of_a_benchmark_flies_the_chosen_unet() -> None:
    bench = benchmark_missions
    for argv, name in (([], "small"), (["--unet", "thesis64"], "thesis64")):
        args = bench.parse(["--n", "2", "--scenarios", "scattered", *argv])
        runs = bench.mission_runs(args, ("scattered", 0.0, "nearest", 0.0, "default"))
        assert len(runs) == 2 and all(r.args[0][r.args[0].index("--unet") + 1] == name for r in runs), runs


def _writes_files(folder: str) -> dict:
    (Path(folder) / "plots").mkdir(parents=True)
    (Path(folder) / "summary.json").write_text('{"success": true}')
    (Path(folder) / "plots" / "fig.png").write_bytes(bytes(range(256)) * 40)
    return {"success": True, "value": 1}


def test_a_run_on_another_node_sends_its_folder_back_to_the_same_path(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """What a Ray task on another machine does (here both ends in one process): it packs the run's folder into its
    result; the caller unpacks it at the run's path. On the caller's own node nothing is packed."""
    node, caller = tmp_path / "node" / "run1", tmp_path / "caller" / "run1"
    run = run_pool.Run("r", _writes_files, (str(node),), str(node))
    result = run_pool._remote(run, caller="another-host/0123")
    assert result["value"] == 1 and run_pool.FILES_KEY in result
    got = run_pool._arrived(run._replace(out=str(caller)), result)
    assert got == {"success": True, "value": 1}  # the files travel beside the result, not in it
    assert sorted(str(p.relative_to(caller)) for p in caller.rglob("*") if p.is_file()) == ["plots/fig.png",
                                                                                          "summary.json"]
    assert (caller / "plots" / "fig.png").read_bytes() == (node / "plots" / "fig.png").read_bytes()
    here = run_pool._remote(run._replace(fn=_square, args=(2,)), caller=run_pool.node_id())
    assert run_pool.FILES_KEY not in here  # same node: the folder is already where the caller looks


def _writes_links(folder: str) -> dict:
    out = Path(folder)
    (out / "bags").mkdir(parents=True)
    (out / "bags" / "run.bag").write_bytes(b"bag data")
    (out / "latest.bag").symlink_to(out / "bags" / "run.bag")  # a link to a file: travels as the file
    (out / "gone.txt").symlink_to(out / "missing.txt")  # dangling: cannot travel
    (out / "bags_link").symlink_to(out / "bags", target_is_directory=True)  # a folder link: not followed
    return {"success": True}


def test_links_in_a_run_folder_travel_as_files_or_are_named_as_not_back(tmp_path: Path) -> None:
    node, caller = tmp_path / "node" / "run1", tmp_path / "caller" / "run1"
    run = run_pool.Run("r", _writes_links, (str(node),), str(node))
    result = run_pool._remote(run, caller="another-host/0123")
    assert "gone.txt" in result["files_not_back"] and "bags_link" in result["files_not_back"], result
    assert "latest.bag" not in result["files_not_back"], result
    got = run_pool._arrived(run._replace(out=str(caller)), result)
    assert got["success"] and "gone.txt" in got["files_not_back"], got
    files = sorted(str(p.relative_to(caller)) for p in caller.rglob("*") if p.is_file())
    assert files == ["bags/run.bag", "latest.bag"], files
    assert not (caller / "latest.bag").is_symlink() and (caller / "latest.bag").read_bytes() == b"bag data"


def test_a_packed_folder_whose_names_leave_it_is_refused_before_anything_is_written(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import io
    import tarfile

    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        for name in ("ok.txt", "../escaped.txt"):
            info = tarfile.TarInfo(name)
            info.size = 2
            tar.addfile(info, io.BytesIO(b"hi"))
    with pytest.raises(ValueError, match="escaped.txt"):
        run_pool.unpack_folder(buffer.getvalue(), tmp_path / "out")
    assert not (tmp_path / "escaped.txt").exists() and not (tmp_path / "out" / "ok.txt").exists()
    result = run_pool._arrived(run_pool.Run("r", _square, (1,), str(tmp_path / "out")),
                               {"success": True, run_pool.FILES_KEY: buffer.getvalue()})
    assert "escaped.txt" in result["files_not_back"] and result["success"]  # reported, the summary kept
    assert "escaped.txt" in capsys.readouterr().err
    truncated = run_pool._arrived(run_pool.Run("r", _square, (1,), str(tmp_path / "out")),
                                  {"success": True, run_pool.FILES_KEY: buffer.getvalue()[:20]})
    assert truncated["success"] and "not unpacked" in truncated["files_not_back"]
    bench = benchmark_missions
    row = bench.aggregate([dict(result, seed=7)])
    assert row["files_not_back"] == [{"seed": 7, "reason": result["files_not_back"]}]


def test_ray_local_instance_gives_the_same_results_and_an_unreachable_cluster_is_refused() -> None:
    pytest.importorskip("ray")  # optional engine: make setup-ray (CI installs it, see tests/skip_allowlist.txt)
    with pytest.raises(run_pool.PoolError, match="cannot reach the Ray cluster"):
        run_pool.RunPool(1, "127.0.0.1:1")
    pool = run_pool.RunPool(2, "local")
    try:
        _check(pool.map(_runs()))
    finally:
        pool.close()


@pytest.mark.e2e
def test_two_workers_fly_a_golden_mission_as_one_worker_did_while_a_failed_run_is_reported(tmp_path: Path) -> None:
    """The golden scattered mission was recorded by one worker alone; flown beside a run that times out, it gives
    the recorded summary to the last digit, and the other run is a failure with its reason (a summary all the
    same: agri_uav/mission.py writes one for every fault)."""
    mission = mission_tool
    name = "scattered-10001"
    good = goldens.CASES[name] + ["--out", str(tmp_path / "good"), "--no-plots"]
    doomed = ["--scenario", "vineyard_row", "--out", str(tmp_path / "doomed"), "--no-plots", "--timeout", "3"]
    results = run_pool.RunPool(2).map([run_pool.Run("good", mission.run_isolated, (good,)),
                                       run_pool.Run("doomed", mission.run_isolated, (doomed,))])
    assert results[1]["success"] is False and results[1]["done_reason"] == "timeout", results[1]
    diff = goldens.differences(goldens.load(name), goldens.record(name, results[0], tmp_path / "good"))
    assert results[0]["success"] and not diff, "\n".join(diff)
