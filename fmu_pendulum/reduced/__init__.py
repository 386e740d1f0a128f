"""Fidelity "reduced": the floating frame of reference with a few elastic shapes of the body
(`model.ReducedPendulum`) and its preload stiffening."""
from .. import body  # noqa: F401  (one thread for NGSolve and BLAS before anything is built)
