"""The sweep engine on real Dask clusters: local, external (dask scheduler + dask worker),
a worker killed mid-sweep, an interrupted client resumed."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from cdpr_sym.cli import main
from cdpr_sym.errors import InputError
from cdpr_sym.sweep.engine import run_study
from cdpr_sym.sweep.results import read_results
from cdpr_sym.sweep.study import parse_study
from cdpr_sym.sweep.tasks import run_one

ROOT = Path(__file__).resolve().parent.parent
BOUND = 120  # seconds any started process may live

SMALL = """
task = "tension"
robot = "ipanema1"
samples = 3
seed = 11
[parameters.fmin]
values = [0.0, 900.0]
[parameters.z]
linspace = [0.3, 1.5, 3]
[parameters.mass_scale]
lognormal = [0.0, 0.3]
max = 3.0
"""

# Runs of a fraction of a second each (a 30^3 grid on a robot with moved anchors).
SLOW = """
task = "workspace"
robot = "ipanema1"
samples = {samples}
seed = 5
[options]
x = [-1.5, 1.5, 30]
y = [-1.2, 1.2, 30]
z = [0.2, 1.8, 30]
[parameters.anchor_offset]
uniform = [0.0, 0.05]
"""


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CDPR_SYM_CACHE", str(tmp_path_factory.mktemp("cc-cache")))
        mp.setenv("PYTHONPATH", str(ROOT))
        yield


def _rows(folder: Path) -> list[dict]:
    table, _ = read_results(folder)
    rows = table.to_pylist()
    for r in rows:
        r.pop("seconds")
    return rows


def _reference(study) -> list[dict]:
    rows = [run_one(study, i) for i in range(study.runs)]
    for r in rows:
        r.pop("seconds")
    return rows


def _runs_per_file(folder: Path) -> list[int]:
    runs: list[int] = []
    for f in sorted(folder.glob("part-*.parquet")):
        runs += pq.read_table(f, columns=["run"]).column("run").to_pylist()
    return runs


def _assert_equal_rows(got: list[dict], want: list[dict]) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(b[k], float):
                assert a[k] == pytest.approx(b[k], rel=1e-12, abs=1e-12), (a["run"], k)
            elif isinstance(b[k], list):
                np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12)
            else:
                assert a[k] == b[k], (a["run"], k)


@pytest.fixture(scope="module")
def local_results(tmp_path_factory):
    """SMALL on a 1-worker and a 2-worker LocalCluster."""
    study = parse_study(SMALL, "small.toml")
    out1, out2 = tmp_path_factory.mktemp("one"), tmp_path_factory.mktemp("two")
    calls: list[tuple[int, int]] = []
    r1 = run_study(study, out1, workers=1, chunk=2)
    r2 = run_study(study, out2, workers=2, chunk=3, progress=lambda d, t: calls.append((d, t)))
    return study, out1, out2, r1, r2, calls


def test_two_workers_equal_one_worker_row_for_row(local_results):
    study, out1, out2, r1, r2, calls = local_results
    assert (r1.workers, r1.tasks, r1.ran) == (1, 9, 18)
    assert (r2.workers, r2.tasks, r2.ran) == (2, 6, 18)
    rows1, rows2 = _rows(out1), _rows(out2)
    assert [r["run"] for r in rows1] == list(range(18))
    assert rows1 == rows2  # every column but the timings, exactly
    _assert_equal_rows(rows1, _reference(study))  # and the library called directly
    statuses = [r["status"] for r in rows1]
    assert statuses[9:] == ["error"] * 9  # fmin 900 > fmax 720
    assert "ok" in statuses[:9] and all(r["message"] for r in rows1 if r["status"] != "ok")
    assert calls[-1] == (18, 18) and len(calls) == 6


def test_out_folder_rules_and_resume_of_a_complete_sweep(local_results):
    study, out1, *_ = local_results
    with pytest.raises(InputError, match="not empty"):
        run_study(study, out1, workers=1)
    before = {p: p.stat().st_mtime_ns for p in out1.glob("part-*.parquet")}
    report = run_study(study, out1, resume=True)
    assert (report.ran, report.skipped) == (0, 18)
    assert {p: p.stat().st_mtime_ns for p in out1.glob("part-*.parquet")} == before
    other = parse_study(SMALL.replace("seed = 11", "seed = 12"), "other.toml")
    with pytest.raises(InputError, match="another study"):
        run_study(other, out1, resume=True)


def test_summarize_from_the_parquet_alone(local_results, capsys):
    study, out1, *_ = local_results
    assert main(["sweep", "--summarize", str(out1), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = _rows(out1)
    ok = [r for r in rows if r["status"] == "ok"]
    assert doc["counts"] == {
        "ok": len(ok),
        "no": sum(r["status"] == "no" for r in rows),
        "error": 9,
        "missing": 0,
    }
    res = np.array([r["residual"] for r in ok])
    q = doc["quantiles"]["residual"]
    assert q["n"] == len(ok) and q["q50"] == pytest.approx(np.median(res), rel=1e-12)
    t3 = np.array([r["tensions"][2] for r in ok])
    assert doc["quantiles"]["tensions[3]"]["q95"] == pytest.approx(np.quantile(t3, 0.95))
    for f in doc["files"]:
        assert (out1 / f).is_file()
    assert "figures/cdf_tensions.png" in doc["files"]
    assert "figures/residual_vs_z.png" in doc["files"]
    text = (out1 / "summary.md").read_text(encoding="utf-8")
    assert "ok 9" not in text or len(ok) == 9
    assert f"error {doc['counts']['error']}" in text


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", *args],
        stdout=subprocess.DEVNULL,
        stderr=log.open("w"),
        start_new_session=True,
        cwd=ROOT,
    )


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    deadline = time.monotonic() + 3
    for p in procs:
        try:
            p.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


@pytest.fixture
def external_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (no nanny)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = _start(
        [
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
        ],
        tmp_path / "scheduler.log",
    )
    procs = [sched]
    try:
        workers = [
            _start(
                [
                    "distributed.cli.dask_worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                tmp_path / f"worker{k}.log",
            )
            for k in range(2)
        ]
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        _stop(procs[::-1])


def test_external_cluster_equals_local_and_survives_a_killed_worker(
    external_cluster, local_results, tmp_path
):
    address, workers = external_cluster
    study, out1, *_ = local_results
    small = tmp_path / "small.toml"
    small.write_text(SMALL, encoding="utf-8")
    out = tmp_path / "remote"
    proc = subprocess.run(
        [sys.executable, "-m", "cdpr_sym", "sweep", str(small), "--out", str(out)]
        + ["--scheduler", address, "--json"],
        capture_output=True,
        text=True,
        timeout=BOUND,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["engine"]["workers"] == 2 and doc["engine"]["scheduler"] == address
    assert _rows(out) == _rows(out1)  # the same Parquet rows as on the laptop

    slow = parse_study(SLOW.format(samples=12), "slow.toml")
    killed: list[int] = []

    lost: list[int] = []

    def kill_one(client, tasks_done):
        if tasks_done == 2 and not killed:
            pids = client.run(os.getpid)
            address_0 = next(a for a, pid in pids.items() if pid == workers[0].pid)
            lost.extend(int(str(k).rsplit("-", 1)[1]) for k in client.processing()[address_0])
            workers[0].kill()
            workers[0].wait(timeout=10)
            killed.append(tasks_done)

    out_k = tmp_path / "killed"
    report = run_study(slow, out_k, scheduler=address, chunk=1, on_task=kill_one)
    assert killed == [2] and report.ran == 12
    runs = _runs_per_file(out_k)
    assert lost  # the killed worker was running tasks: Dask had to run them again
    assert sorted(runs) == list(range(12))  # every run exactly once
    rows = _rows(out_k)
    assert all(r["status"] == "ok" for r in rows)
    ref = _reference(slow)
    assert [r["inside"] for r in rows] == [r["inside"] for r in ref]


def test_interrupted_client_then_resume(tmp_path, capsys):
    study_file = tmp_path / "slow.toml"
    study_file.write_text(SLOW.format(samples=12), encoding="utf-8")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cdpr_sym", "sweep", str(study_file), "--out", str(out)]
    proc = subprocess.Popen(
        cmd + ["--workers", "1", "--chunk", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        cwd=ROOT,
    )
    try:
        deadline = time.monotonic() + BOUND
        while len(list(out.glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("part-*.parquet")}
    done = sorted(_runs_per_file(out))
    assert 3 <= len(done) < 12
    assert main(["sweep", "--summarize", str(out), "--json"]) == 0
    partial = json.loads(capsys.readouterr().out)
    assert partial["status"] == "incomplete" and partial["counts"]["missing"] == 12 - len(done)
    assert main(["sweep", str(study_file), "--out", str(out), "--resume", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "ok"
    assert doc["engine"]["skipped"] == len(done) and doc["engine"]["ran"] == 12 - len(done)
    assert doc["counts"] == {"ok": 12, "no": 0, "error": 0, "missing": 0}
    after = {p.name: p.stat().st_mtime_ns for p in out.glob("part-*.parquet")}
    assert all(after[name] == t for name, t in before.items())  # nothing finished was rerun
    assert sorted(_runs_per_file(out)) == list(range(12))
