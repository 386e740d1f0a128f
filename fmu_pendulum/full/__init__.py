"""Fidelity "full": nonlinear plane-stress elastodynamics with a composed energy–momentum scheme
(`model.FullPendulum`), its time schemes, predictor, Newton iteration and tangents."""
from .. import body  # noqa: F401  (one thread for NGSolve and BLAS before anything is built)
