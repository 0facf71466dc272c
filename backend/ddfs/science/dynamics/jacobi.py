"""Batched cyclic Jacobi eigen-solver for many small symmetric matrices at once.

LAPACK solves one matrix per call; for a sweep of 10^4 grid points of a 4 x 4 problem its
per-call cost dominates. Here every matrix entry is one contiguous vector over the batch,
so each Jacobi rotation is a fixed few dozen whole-batch vector operations, written
in place into buffers allocated once: a fresh 80 kB temporary per operation costs page
faults that made the rotations four times slower.

The method is the classical cyclic Jacobi iteration (Golub & Van Loan, Matrix
Computations, 4th ed., section 8.5): rotations in the (p, q) planes, one sweep visiting every
pair, with the rotation computed in the stable form of Rutishauser. It converges
quadratically, and its eigenvalues carry an absolute error of a few ulps of the matrix norm,
like LAPACK's. A pair whose off-diagonal entry is already negligible at every point of the
batch is skipped (threshold Jacobi), so the last sweep costs little.
"""

from __future__ import annotations

import numpy as np

from ddfs.science.errors import InvalidInput

__all__ = ["OFF_DIAGONAL_RTOL", "MAX_SWEEPS", "jacobi_eigh"]

#: Iteration stops when the off-diagonal Frobenius norm of every matrix is below this
#: fraction of its Frobenius norm. Eigenvalues then err by about its square times the norm
#: over the relative gap (far below round-off), eigenvectors by about it over the relative
#: gap; quadratic convergence makes a tighter value cost one more partial sweep.
OFF_DIAGONAL_RTOL = 1e-11

#: Quadratic convergence needs 3-4 sweeps for n <= 5; more means a pathological batch.
MAX_SWEEPS = 12

# Added to the rotation's denominator so that a pair with a_pq = 0 and a_pp = a_qq gives
# t = 0 (no rotation) instead of 0/0.
_TINY = 1e-300


def jacobi_eigh(A: np.ndarray, *, overwrite_a: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and orthonormal eigenvectors of a batch of real symmetric matrices.

    Parameters
    ----------
    A : numpy.ndarray
        Shape ``(n, n, B)``, batch last; symmetric (only the lower triangle is read).
    overwrite_a : bool
        Rotate A's own entries in place (A is destroyed), as scipy's ``overwrite_a``: saves
        a copy of the batch when the caller has no further use for A.

    Returns
    -------
    w : numpy.ndarray
        Shape ``(n, B)``, eigenvalues in no particular order.
    V : numpy.ndarray
        Shape ``(n, n, B)``, mode-major: V[j, :, b] is the unit eigenvector of w[j, b]
        (V[j] is one contiguous block, so callers can transform whole modes at once).

    Raises
    ------
    ValueError
        If A is not a batch of square matrices.

    Long because one rotation is a few dozen in-place vector operations on buffers that pass
    from one pair to the next (the old a_kp vector becomes the next scratch ``tmp``): split into
    functions, each (p, q) pair would pay a Python call and hand back its buffers, on the sweep's
    inner loop (10 pairs a sweep for n = 5, batches of thousands of matrices at a time).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 3 or A.shape[0] != A.shape[1]:
        raise InvalidInput(f"jacobi_eigh needs shape (n, n, B), got {A.shape}")
    n, _, B = A.shape
    # entries are rotated in place only if each is a writeable contiguous vector
    overwrite_a = overwrite_a and A.flags.writeable and A.strides[2] == A.itemsize
    # a[i][j] is a[j][i]: one vector per unordered pair. v[j] is the (n, B) block of
    # eigenvector column j, so a column rotation is three whole-block operations.
    a = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            a[i][j] = a[j][i] = A[i, j] if overwrite_a else np.array(A[i, j])  # rotated in place
    V = np.zeros((n, n, B))  # the result, mode-major; v[j] stays the block of mode j
    v = list(V)
    for j in range(n):
        v[j][j] = 1.0
    # squared Frobenius norm, from the lower triangle (the upper one is never read)
    scale = sum(a[i][i] ** 2 for i in range(n)) + 2.0 * sum(a[i][j] ** 2 for i in range(n) for j in range(i))
    limit = OFF_DIAGONAL_RTOL**2 * scale  # per matrix, on the sum over i > j of a_ij^2
    pair_limit = limit / max(n * (n - 1), 1)
    # scratch vectors: A's unused upper triangle when it may be overwritten, else new ones
    spare = [A[i, j] for i in range(n) for j in range(i + 1, n)] if overwrite_a else []
    dd, two, r, t, c, s, tmp, tmp2 = (spare.pop() if spare else np.empty(B) for _ in range(8))
    vtmp, vtmp2 = np.empty((n, B)), np.empty((n, B))
    mul, add, sub = np.multiply, np.add, np.subtract
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        for sweep in range(MAX_SWEEPS):
            off = sum(a[i][j] ** 2 for i in range(n) for j in range(i))
            if np.all(off <= limit):
                break
            for p in range(n - 1):
                for q in range(p + 1, n):
                    apq = a[p][q]
                    if sweep:  # the first sweep rotates every pair anyway
                        mul(apq, apq, out=tmp)
                        if not np.any(tmp > pair_limit):
                            continue
                    app, aqq = a[p][p], a[q][q]
                    # t = tan(angle) = sign(d) 2 a_pq / (|d| + sqrt(d^2 + 4 a_pq^2)), d = a_qq - a_pp:
                    # the smaller of the two roots, which keeps the rotation below 45 degrees.
                    sub(aqq, app, out=dd)
                    add(apq, apq, out=two)
                    mul(dd, dd, out=r)
                    mul(two, two, out=tmp)
                    add(r, tmp, out=r)
                    np.sqrt(r, out=r)
                    add(r, _TINY, out=r)
                    np.copysign(r, dd, out=r)
                    add(r, dd, out=r)
                    np.divide(two, r, out=t)
                    mul(t, t, out=c)
                    add(c, 1.0, out=c)
                    np.sqrt(c, out=c)
                    np.divide(1.0, c, out=c)
                    mul(t, c, out=s)
                    mul(t, apq, out=tmp)
                    sub(app, tmp, out=app)
                    add(aqq, tmp, out=aqq)
                    apq.fill(0.0)
                    for k in range(n):
                        if k == p or k == q:
                            continue
                        akp, akq = a[k][p], a[k][q]
                        mul(akp, c, out=tmp)
                        mul(akq, s, out=tmp2)
                        sub(tmp, tmp2, out=tmp)        # new a_kp
                        mul(akp, s, out=tmp2)
                        mul(akq, c, out=akq)
                        add(akq, tmp2, out=akq)        # new a_kq, in place
                        a[k][p] = a[p][k] = tmp
                        tmp = akp                      # the old a_kp buffer is free again
                    vp, vq = v[p], v[q]
                    mul(vp, s, out=vtmp2)
                    mul(vq, s, out=vtmp)
                    mul(vp, c, out=vp)
                    sub(vp, vtmp, out=vp)              # c v_p - s v_q
                    mul(vq, c, out=vq)
                    add(vq, vtmp2, out=vq)             # s v_p + c v_q
    return np.stack([a[i][i] for i in range(n)]), V
