"""A sweep's worker keeps the memory its runs free (tarek.sweep.worker.keep_freed_memory):
under Dask's ``MALLOC_TRIM_THRESHOLD_`` every run's arrays were fresh pages from the kernel."""

import platform
import subprocess
import sys

import pytest

# 40 arrays of 8 MB made, written and freed, as a worker's runs do with their records; prints the
# page faults this cost. "setup": a worker set up as a sweep sets it up (WorkerSetup) first
_SCRIPT = """
import resource, sys
import numpy as np
np._core.multiarray._set_madvise_hugepage(False)  # 4 KiB pages whatever the kernel's THP setting
if sys.argv[1] == "setup":
    from tarek.sweep.worker import WorkerSetup
    plugin = WorkerSetup()
    plugin.setup(None)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(40):
    a = np.empty(1 << 20)
    a[:] = 1.0
    del a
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
    pages = 40 * (8 << 20) // 4096
    assert plain > 0.9 * pages  # the control: each array's pages faulted in afresh
    assert set_up < 0.05 * pages  # the first array's, once
