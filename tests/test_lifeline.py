"""Child processes die with their parent at once, from their first moment:
an xatlas worker whose bake is killed while it is still starting (its
imports take seconds on a loaded machine) must not outlive the bake."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from baker.io.files import _pid_alive

# generous: the worker's stand-in import below blocks for 120 s, so a worker
# that outlives its parent is caught however slow the machine
GONE_WITHIN = 20.0

SPAWN = """
import os, subprocess, sys, time
from baker.unwrap.warm import worker_command, worker_env
env = worker_env()
env["PYTHONPATH"] = sys.argv[1]  # a numpy whose import blocks: a worker slow to start
p = subprocess.Popen(worker_command(["--serve"], None), env=env, stdin=subprocess.PIPE,
                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
print(p.pid, flush=True)
time.sleep(float(sys.argv[2]))
os._exit(0)  # the bake dies (as SIGTERM or SIGKILL would end it) while its worker starts
"""


def _gone(pid: int) -> bool:
    deadline = time.monotonic() + GONE_WITHIN
    while time.monotonic() < deadline:
        if not _pid_alive(pid):
            return True
        time.sleep(0.05)
    return False


def test_an_unwrap_worker_still_importing_dies_with_its_bake(tmp_path):
    fake = tmp_path / "slow" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("import time\ntime.sleep(120)\n")
    for wait in ("0", "1.5"):  # the parent dies before, or after, the worker arms its guard
        out = subprocess.run([sys.executable, "-c", SPAWN, str(tmp_path / "slow"), wait],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        pid = int(out.stdout.split()[0])
        try:
            assert _gone(pid), f"the worker {pid} outlived its parent (wait {wait} s)"
        finally:
            if _pid_alive(pid):
                os.kill(pid, 9)


BATCH_SPAWN = """
import os, sys, time
from baker.batch import local
os.environ["PYTHONPATH"] = sys.argv[1]  # a numpy whose import blocks: a worker slow to start
w = local._spawn()
print(w.proc.pid, flush=True)
time.sleep(float(sys.argv[2]))
os._exit(0)  # the batch dies while its worker starts
"""


def test_a_batch_worker_still_importing_dies_with_its_batch(tmp_path):
    fake = tmp_path / "slow" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("import time\ntime.sleep(120)\n")
    for wait in ("0", "1.5"):
        out = subprocess.run([sys.executable, "-c", BATCH_SPAWN, str(tmp_path / "slow"), wait],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             timeout=60)
        assert out.returncode == 0
        pid = int(out.stdout.split()[0])
        try:
            assert _gone(pid), f"the batch worker {pid} outlived its batch (wait {wait} s)"
        finally:
            if _pid_alive(pid):
                os.kill(pid, 9)
