"""The allocator setting of evaluating processes: freed arrays are reused, not faulted in again."""

import os
import subprocess
import sys

from evo.backends.allocator import DISABLE_ENV, retain_freed_memory

# A fresh process allocates 8 arrays of 2 MB together, writes them, frees them, 20 times, and
# prints the minor page faults per round after the first (the kernel zeroing fresh pages).
_ROUNDS = """
import resource, sys
import numpy as np
if sys.argv[1] == "pinned":  # the setting as every backend applies it: through evaluate_pinned
    sys.path.insert(0, sys.argv[2])
    from toy_problems import ToyProblem
    from evo.backends.base import evaluate_pinned
    evaluate_pinned(ToyProblem(), np.zeros((2, 6), dtype=np.int64))
    print(True)
else:
    from evo.backends.allocator import retain_freed_memory
    print(retain_freed_memory())
faults = []
for _ in range(21):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    arrays = [np.ones(1 << 18) for _ in range(8)]
    del arrays
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(sum(faults[1:]) / 20)
"""


def _faults_per_round(disabled: bool, how: str = "direct") -> tuple[bool, float]:
    env = dict(os.environ)
    env.pop(DISABLE_ENV, None)
    if disabled:
        env[DISABLE_ENV] = "1"
    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run(
        [sys.executable, "-c", _ROUNDS, how, here],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return out[0] == "True", float(out[1])


def test_freed_arrays_are_reused_instead_of_faulted_in_again():
    applied, tuned = _faults_per_round(disabled=False)
    skipped, default = _faults_per_round(disabled=True)
    assert applied and not skipped
    # 16 MB freed each round: the default allocator returns it to the kernel (4096 pages of
    # 4 KiB to fault in again), the tuned one keeps it
    assert default > 1000
    assert tuned < 0.05 * default
    _, through_backend = _faults_per_round(disabled=False, how="pinned")
    assert through_backend < 0.05 * default  # every backend evaluates through evaluate_pinned


def test_the_setting_is_applied_once_and_reported():
    assert retain_freed_memory() is retain_freed_memory()
