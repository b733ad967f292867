"""Independent runs (missions, RL episodes in the simulator) side by side: local worker threads or a Ray cluster.

Each run is a subprocess tree of its own (roslaunch with a private master, ROS_HOME and no MAVLink ports, see
agri_uav/mission.py --isolated), so a worker thread only waits for it and the runs share nothing but the CPUs. Under
lockstep a mission's result does not depend on the load, so N workers give the very results one worker gives.

Engines: ``local`` (default): ``workers`` threads on this machine. ``ray``: every run is a Ray task on an existing
cluster (``ray_address``: "auto", "ray://host:10001" or "host:6379") or on a local instance (``ray_address``
"local"); each node needs this workspace at the same path, set up (`make setup setup-ray`), and its Ray started from
a shell that sourced catkin_ws/devel/setup.bash. A run that fails or raises is reported with its reason and never
stops the others; results come back in the order the runs were given. A run that names its output folder
(``Run.out``) and ran on another node than the caller's sends that folder back with its result (bag, logs,
summary: a gzip'd tar in Ray's object store), unpacked at the same path here (a folder that cannot come back is
named in the result, ``files_not_back``); on the caller's own node the folder is already in place.
"""
from __future__ import annotations

import concurrent.futures as cf
import io
import os
import shutil
import socket
import sys
import tarfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

from tqdm import tqdm
from agri_uav import ROOT



class Run(NamedTuple):
    """One run: ``fn(*args)`` returns a dict (its summary), or None when it produced none; ``out``: the folder it
    writes its files into (sent back from another node), None for a run whose result is all it makes."""

    name: str
    fn: Callable[..., Optional[Dict[str, Any]]]
    args: Sequence[Any]
    out: Optional[str] = None


class PoolError(ValueError):
    """Bad pool settings (workers, Ray address): raised before any run starts."""


def check_workers(workers: Optional[int]) -> int:
    """``workers`` (default: the number of CPUs) after checking it is a positive integer."""
    n = (os.cpu_count() or 1) if workers is None else workers
    if not isinstance(n, int) or n < 1:
        raise PoolError(f"WORKERS must be a positive integer, got {workers!r}")
    return n


def _safe(run: Run) -> Dict[str, Any]:
    """The run's result, or a failure record with its reason (an exception never escapes a worker)."""
    try:
        result = run.fn(*run.args)
    except (Exception, SystemExit) as exc:  # a crashed run is a failed run, the others go on
        return {"success": False, "failed_run": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
    if result is None:
        return {"success": False, "failed_run": "no summary written (see the run's launch.log)"}
    return result


def _check_reachable(address: str, timeout_s: float = 3.0) -> None:
    """PoolError unless a host:port (or ray://host:port) address accepts a TCP connection: Ray itself retries an
    unreachable address for minutes before it gives up."""
    if address in ("local", "auto"):
        return
    host, _, port = address.split("://", 1)[-1].rpartition(":")
    if not host or not port.isdigit():
        raise PoolError(f"RAY_ADDRESS must be 'local', 'auto', host:port or ray://host:port, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise PoolError(f"cannot reach the Ray cluster at RAY_ADDRESS={address!r}: {exc}") from exc


FILES_KEY = "_run_files"
"""Key of the packed output folder in a result while it travels back from a Ray node (popped on arrival)."""


def pack_folder(folder: Path) -> Tuple[bytes, List[str]]:
    """The files under ``folder`` as a gzip'd tar, names relative to it, and the names it could not pack. A link to
    a file travels as that file's content (the caller's side gets plain files only, see :func:`unpack_folder`); a
    dangling link, or anything else that is neither a file nor a folder, is left out and named."""
    buffer, left_out = io.BytesIO(), []
    with tarfile.open(fileobj=buffer, mode="w:gz", compresslevel=1, dereference=True) as tar:
        for path in sorted(Path(folder).rglob("*")):
            name = str(path.relative_to(folder))
            if path.is_file():  # follows a link: its target's content under the link's name
                tar.add(str(path), arcname=name, recursive=False)
            elif not path.is_dir() or path.is_symlink():  # a link to a folder is not walked: named, not followed
                left_out.append(name)
    return buffer.getvalue(), left_out


def unpack_folder(data: bytes, folder: Path) -> List[Path]:
    """Write the files of :func:`pack_folder`'s tar under ``folder``; the paths written. ValueError, before writing
    anything, for a member that is not a plain file or whose name leaves the folder."""
    folder = Path(folder).resolve()
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        members = tar.getmembers()
        for m in members:
            target = (folder / m.name).resolve()
            if not m.isfile() or Path(m.name).is_absolute() or folder not in target.parents:
                raise ValueError(f"refused a run's file {m.name!r}: not a plain file inside {folder}")
        written = []
        for m in members:
            target = folder / m.name
            target.parent.mkdir(parents=True, exist_ok=True)
            source = tar.extractfile(m)
            assert source is not None  # a plain file, checked above
            with open(target, "wb") as f:
                shutil.copyfileobj(source, f)
            written.append(target)
    return written


def node_id() -> str:
    """This machine: its host name and /etc/machine-id (two nodes cloned from one image may share a host name)."""
    try:
        machine = Path("/etc/machine-id").read_text(encoding="utf-8").strip()
    except OSError:
        machine = ""
    return f"{socket.gethostname()}/{machine}"


def _remote(run: Run, caller: str) -> Dict[str, Any]:
    """:func:`_safe` on a Ray node, with the run's output folder packed in when that node is not the caller's
    (``caller``: the caller's :func:`node_id`)."""
    result = _safe(run)
    if run.out is not None and node_id() != caller and Path(run.out).is_dir():
        try:
            data, left_out = pack_folder(Path(run.out))
        except OSError as exc:  # the summary still comes back; the files stay on that node, and the result says so
            return dict(result, files_not_back=f"left on {socket.gethostname()}: {exc}")
        result = dict(result, **{FILES_KEY: data})
        if left_out:
            result["files_not_back"] = f"left on {socket.gethostname()} (not files): {', '.join(left_out)}"
    return result


def _arrived(run: Run, result: Dict[str, Any]) -> Dict[str, Any]:
    """A Ray result as the caller keeps it: its packed folder, if any, unpacked at ``run.out``; a folder that did
    not come back is named in the result (``files_not_back``) and on stderr."""
    data = result.pop(FILES_KEY, None)
    if data is not None and run.out is not None:
        try:
            unpack_folder(data, Path(run.out))
        except Exception as exc:  # a corrupt or refused tar costs the files, never the run's summary
            result["files_not_back"] = f"not unpacked: {type(exc).__name__}: {exc}"
    if "files_not_back" in result:
        print(f"run_pool: {run.name}: files {result['files_not_back']}", file=sys.stderr)
    return result


class RunPool:
    """Runs :class:`Run` s on ``workers`` local threads, or as Ray tasks when ``ray_address`` is given."""

    def __init__(self, workers: Optional[int] = None, ray_address: Optional[str] = None) -> None:
        self.workers = check_workers(workers)
        self.ray_address = ray_address or None
        self.engine = "ray" if self.ray_address else "local"
        self._ray = self._connect_ray() if self.ray_address else None

    def _connect_ray(self) -> Any:
        try:
            import ray
        except ImportError as exc:
            raise PoolError("RAY_ADDRESS is set but Ray is not installed: run `make setup-ray`") from exc
        _check_reachable(self.ray_address)
        try:
            if self.ray_address == "local":
                ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=self.ray_address, include_dashboard=False, log_to_driver=False)
        except Exception as exc:  # ConnectionError, TimeoutError, ValueError: all mean "no cluster there"
            raise PoolError(f"cannot reach the Ray cluster at RAY_ADDRESS={self.ray_address!r}: {exc}") from exc
        return ray

    def map(self, runs: Sequence[Run], desc: str = "runs") -> List[Dict[str, Any]]:
        """Every run's result (or failure record), in the order given; a bar shows done / running / failed."""
        bar = tqdm(total=len(runs), desc=desc, unit="run")
        counts = {"running": 0, "failed": 0}
        lock = threading.Lock()

        def track(result: Dict[str, Any]) -> None:
            with lock:
                counts["running"] -= 1
                counts["failed"] += 0 if result.get("success") else 1
                bar.set_postfix(running=counts["running"], failed=counts["failed"])
                bar.update(1)

        try:
            if self._ray is not None:
                return self._map_ray(runs, counts, track)
            with cf.ThreadPoolExecutor(max_workers=self.workers) as pool:
                def job(run: Run) -> Dict[str, Any]:
                    with lock:
                        counts["running"] += 1
                    result = _safe(run)
                    track(result)
                    return result

                return list(pool.map(job, runs))
        finally:
            bar.close()

    def _map_ray(self, runs: Sequence[Run], counts: Dict[str, int],
                 track: Callable[[Dict[str, Any]], None]) -> List[Dict[str, Any]]:
        ray = self._ray
        for run in runs:  # functions of test or tool files travel by value: Ray workers cannot import those files
            module = sys.modules.get(getattr(run.fn, "__module__", ""))
            if module is not None and str(getattr(module, "__file__", "")).startswith(str(ROOT / "tests")):
                ray.cloudpickle.register_pickle_by_value(module)
        remote = ray.remote(num_cpus=1)(_remote)
        here = node_id()
        pending = [remote.remote(run, here) for run in runs]
        counts["running"] = len(pending)
        index = {ref: i for i, ref in enumerate(pending)}  # a finished ref is dropped: its files leave the store
        results: List[Optional[Dict[str, Any]]] = [None] * len(pending)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                i = index.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # the task's worker died: the run failed, the others go on
                    result = {"success": False, "failed_run": f"ray task lost: {exc}"}
                results[i] = _arrived(runs[i], result)
                track(results[i])
        return [r or {"success": False, "failed_run": "no result"} for r in results]

    def close(self) -> None:
        if self._ray is not None and self.ray_address == "local":
            self._ray.shutdown()


def run_all(runs: Sequence[Run], workers: Optional[int], ray_address: Optional[str],
            desc: str = "runs") -> Tuple[List[Dict[str, Any]], str, float]:
    """(results in the order given, engine name, wall s) of ``runs`` on a pool that is closed afterwards;
    PoolError before any run starts when the settings are bad."""
    pool = RunPool(workers, ray_address)
    started = time.monotonic()
    try:
        return pool.map(runs, desc=desc), pool.engine, time.monotonic() - started
    finally:
        pool.close()
