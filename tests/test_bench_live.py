"""``monitor bench --live``'s accounting of a process tree whose workers die and are started again."""

from __future__ import annotations

import subprocess
import sys
import time

from monitor.apps.bench_live import _cpu_s, _rss_mb, _tree

# A parent that starts a child burning ~0.4 s of CPU, reaps it, then waits to be killed.
_PARENT = """
import subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", "import time\\nt = time.process_time()\\nwhile time.process_time() - t < 0.4: pass\\ntime.sleep(1.0)"])
print(child.pid, flush=True)
child.wait()
print("reaped", flush=True)
time.sleep(60)
"""


def test_a_dead_and_reaped_worker_keeps_its_cpu_in_the_tree_and_its_pid_is_skipped():
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        time.sleep(0.2)
        assert child in _tree(parent.pid)
        assert parent.stdout.readline().strip() == "reaped"
        pids = [parent.pid, child]  # the child is gone: its stat can no longer be read
        assert child not in _tree(parent.pid)
        assert _cpu_s(pids) >= 0.35  # the reaped child's CPU is in its parent's
        assert _rss_mb(pids) > 0
    finally:
        parent.kill()
        parent.wait()
