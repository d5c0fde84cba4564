"""How many worker processes a test's own process pool may use.

Under pytest-xdist (``make test``: two xdist workers on two cores) a module that spawns a pool of
two beside the other xdist worker runs three or four CPU-bound processes on two cores, and the
timing-sensitive DDS tests on the other worker starve (measured: the lockstep graph's setpoint sine
not heard within 2 x 60 s, a graph run 0.43 mm off its in-process replay). There the pool is one
process; run alone (``pytest test/test_diagnose_shared.py``) it is two."""
import os


def pool_size() -> int:
    return 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
