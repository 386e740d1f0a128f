"""One thread for NGSolve and for every BLAS the process has loaded: the same inputs give the same
bits on any machine (a reduction split over threads sums in another order).

`pin()` runs when `fmu_pendulum.body` is first imported, before any model is built. It limits
the BLAS libraries loaded by then (NGSolve's OpenBLAS, NumPy's and SciPy's) with threadpoolctl,
which works also when the host imported NumPy before this package (an FMU host does), where an
``OPENBLAS_NUM_THREADS`` set now would come too late.
"""
from __future__ import annotations


def pin() -> None:
    """Set NGSolve's task manager and the loaded BLAS libraries to one thread."""
    import ngsolve
    import scipy.linalg  # noqa: F401  (loads SciPy's BLAS, so that it is limited too)
    import scipy.sparse.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    ngsolve.SetNumThreads(1)
    threadpool_limits(1)
