"""ddfs.allocator: the glibc thresholds are set in a fresh process, and importing ddfs sets nothing."""

import subprocess
import sys

import pytest

PROBE = """
import ctypes, resource, sys
import numpy as np
import ddfs.science.dynamics  # importing must not change the allocator
from ddfs.allocator import keep_freed_memory

def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt

def churn():
    f0 = faults()
    for _ in range(20):
        a = [np.ones(250_000) for _ in range(8)]  # 8 x 2 MB, freed at once
        del a
    return faults() - f0

churn()
before = churn()
assert keep_freed_memory() is True
churn()
after = churn()
print(before, after)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc thresholds")
def test_keep_freed_memory_stops_the_page_faults_of_repeated_temporaries():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True).stdout.split()
    before, after = int(out[0]), int(out[1])
    # by default every round of 2 MB temporaries is a fresh mapping: thousands of faults;
    # with the thresholds raised the heap keeps the blocks and the second churn faults rarely
    assert before > 1000
    assert after < before / 10
