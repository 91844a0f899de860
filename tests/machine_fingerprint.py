"""Which floating-point build a test runs on: for references recorded on one machine.

A population digest is bit-exact only for one set of numerical kernels: the same NumPy and SciPy
builds, the same OpenBLAS kernel (chosen by CPU, or forced by ``OPENBLAS_CORETYPE``) and the
same NumPy SIMD dispatch. The quadrotor's paper data sit at the rounding floor (training MSE
around 1e-18 Nm^2), so two kernels that both compute correctly evolve different populations.

A test that compares with a digest recorded elsewhere therefore states the fingerprint it was
recorded on, always checks properties that hold on every machine (with tolerances and a stated
reason), and compares the digest itself only where the fingerprint matches. Reproducibility on
the machine running the suite (same seed, same bits, whatever the backend or a resume) is
checked within one run by the tests that compare two runs, never against a recorded value.
"""

from __future__ import annotations

import numpy as np
import scipy
import scipy.linalg  # noqa: F401  (loads SciPy's own BLAS, so that it is listed too)
from threadpoolctl import threadpool_info


def blas_kernel() -> str:
    """The BLAS builds and kernel families in use (NumPy's and SciPy's), e.g. ``"... SkylakeX"``."""
    pools = [
        f"{pool.get('internal_api')} {pool.get('version')} {pool.get('architecture')}"
        for pool in threadpool_info()
        if pool.get("user_api") == "blas"
    ]
    return "; ".join(sorted(set(pools))) or "unknown"


def numpy_simd() -> str:
    """The SIMD targets NumPy dispatches its loops to here (as ``numpy.show_runtime`` lists)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return " ".join(f for f in __cpu_dispatch__ if __cpu_features__[f]) or "baseline"


def fingerprint() -> dict[str, str]:
    """NumPy and SciPy versions, the BLAS kernel and the SIMD level of this process."""
    return {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": blas_kernel(),
        "simd": numpy_simd(),
    }


def matches(recorded: dict[str, str]) -> bool:
    """Whether this process computes with the kernels a reference was recorded on."""
    return fingerprint() == recorded
