"""advtest: scenario-based adversarial safety testing for automated-parking RL policies."""

import os as _os

# advtest's matrices are tiny (a 256-wide MLP, a few dozen boxes): a multi-threaded BLAS only
# adds contention with the worker processes (measured 4x slower at batch 16). Respect a user's
# own setting; this only takes effect if numpy is not imported yet.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
