"""A sweep's worker keeps the memory its runs free (tarek.sweep.worker.keep_freed_memory):
under Dask's ``MALLOC_TRIM_THRESHOLD_`` every run's arrays were fresh pages from the kernel."""

import platform
import subprocess
import sys

import pytest

# 10 rounds of 10 arrays of 8 MB made, written and freed in a thread (the worker's task thread), as a
# worker's groups of runs do with their records; prints the page faults this cost. "setup": a worker
# set up as a sweep sets it up (WorkerSetup) first
_SCRIPT = """
import resource, sys, threading
import numpy as np
np._core.multiarray._set_madvise_hugepage(False)  # 4 KiB pages whatever the kernel's THP setting
if sys.argv[1] == "setup":
    from tarek.sweep.worker import WorkerSetup
    plugin = WorkerSetup()
    plugin.setup(None)
def rounds():
    for _ in range(10):
        arrays = [np.empty(1 << 20) for _ in range(10)]
        for a in arrays:
            a[:] = 1.0
        del arrays
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
thread = threading.Thread(target=rounds)
thread.start()
thread.join()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
if sys.argv[1] == "setup":
    plugin.teardown(None)
"""


def _faults(how: str) -> int:
    env = {"MALLOC_TRIM_THRESHOLD_": "65536", "PATH": ""}  # what Dask's nanny sets for its workers
    out = subprocess.run([sys.executable, "-c", _SCRIPT, how], env=env, capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1])


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallopt only")
def test_a_set_up_worker_reuses_freed_pages_under_dask_s_trim_threshold():
    plain, set_up = _faults("plain"), _faults("setup")
    pages = 100 * (8 << 20) // 4096
    assert plain > 0.9 * pages, plain  # the control: each array's pages faulted in afresh
    assert set_up < 0.15 * pages, set_up  # the first round's, once
