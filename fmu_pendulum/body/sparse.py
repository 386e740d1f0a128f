"""NGSolve sparse matrices as SciPy CSR matrices."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def to_csr(mat, shape) -> sp.csr_matrix:
    """The NGSolve matrix `mat` (anything with COO()) as a SciPy CSR matrix of the given shape."""
    rows, cols, vals = mat.COO()
    return sp.csr_matrix((np.asarray(vals), (np.asarray(rows), np.asarray(cols))), shape=shape)
