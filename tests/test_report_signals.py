"""`cdpr-sym report` killed by SIGTERM leaves no temporary folder and no compiler running
(issue 11, item 8): a real report in a subprocess, with a stand-in C compiler that starts a
child of its own (as cc starts cc1, as and ld) and records both process ids."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FAKE_CC = """#!/bin/sh
case "$1" in --version) echo "fakecc 1.0"; exit 0;; esac
echo $$ >> "$FAKE_CC_PIDS"
sleep 120 &
echo $! >> "$FAKE_CC_PIDS"
wait
"""


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (a zombie has ended; its new parent reaps it)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rfind(")") + 2 :].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_during_the_compile_removes_the_temporary_folder_and_the_compiler(
    tmp_path: Path, signum: int
) -> None:
    cc = tmp_path / "fakecc"
    cc.write_text(FAKE_CC)
    cc.chmod(0o755)
    pids = tmp_path / "pids"
    out = tmp_path / "R"
    env = dict(
        os.environ,
        PYTHONPATH=str(ROOT),
        CC=str(cc),
        FAKE_CC_PIDS=str(pids),
        CDPR_SYM_CACHE=str(tmp_path / "cache"),
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdpr_sym", "report", "ipanema1", "--quick", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if pids.exists() and len(pids.read_text().split()) >= 2:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        else:
            pytest.fail("the report never started the C compiler")
        started = [int(p) for p in pids.read_text().split()]
        assert all(_running(p) for p in started)
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".R.tmp-")]
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if signum == signal.SIGTERM:
        assert proc.returncode == 128 + signal.SIGTERM, err
        assert "cdpr-sym report: terminated by SIGTERM" in err
    else:
        assert proc.returncode == 130 and "cdpr-sym: interrupted" in err, err
    assert "Traceback" not in err
    assert [p.name for p in tmp_path.iterdir() if ".tmp-" in p.name] == []
    assert not out.exists()
    time.sleep(0.2)
    assert [p for p in started if _running(p)] == []
