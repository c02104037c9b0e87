"""Linear algebra back ends for M df/dt = -K f: sparse LU, or Kronecker + fast diagonalisation.

Both expose the same small interface in their own ordering of the unknowns:
``M``, ``K``, ``solve(alpha, beta, r)`` for (alpha M + beta K) x = r with the operator
prepared once per (alpha, beta) and reused for every later call (the factorisation of a
fixed-step time-stepper is computed once), ``to_dofs``/``from_dofs`` between that ordering
and scikit-fem's.
"""
import numpy as np
from scipy.sparse.linalg import LinearOperator, gmres, splu

from . import steady, tensor


class DirectSystem:
    """Sparse LU (SuperLU) of alpha M + beta K, one factorisation per (alpha, beta)."""

    def __init__(self, basis, tau_v, D, shear_rate, u):
        self.M, self.K = steady.assemble(basis, tau_v, D, shear_rate, u)
        self._lu = {}

    def solve(self, alpha, beta, r):
        key = (float(alpha), float(beta))
        if key not in self._lu:
            self._lu[key] = splu((alpha * self.M + beta * self.K).tocsc())
        return self._lu[key].solve(r)

    def to_dofs(self, x):
        return x

    def from_dofs(self, x):
        return x


class TensorSystem:
    """GMRES on alpha M + beta K preconditioned by the fast diagonalisation of alpha M + beta P.

    ``rtol`` is the residual tolerance relative to ||(|alpha M| + |beta K|) |x|||: mass
    (1^T M x) is then conserved to about that level per step.
    """

    def __init__(self, vmesh, basis, tau_v, D, A, u, rtol=1e-13):
        self.op = tensor.build_operator(vmesh, basis, tau_v, D, A, u)
        self.M, self.K = self.op.mass(), self.op.stiffness()
        self.rtol = rtol
        self._fd = {}
        self.iterations = 0

    def solve(self, alpha, beta, r):
        key = (float(alpha), float(beta))
        if key not in self._fd:
            fd = tensor.FastDiagonalisation(self.op, alpha, beta)
            A = (alpha * self.M + beta * self.K).tocsr()
            self._fd[key] = (fd, A, abs(A))
        fd, A, absA = self._fd[key]
        x0 = fd.solve(r)
        scale = np.linalg.norm(absA @ np.abs(x0))
        if np.linalg.norm(A @ x0 - r) <= self.rtol * scale:
            return x0
        count = [0]

        def cb(_):
            count[0] += 1

        pre = LinearOperator(A.shape, matvec=fd.solve, dtype=float)
        x, info = gmres(A, r, x0=x0, M=pre, rtol=0.0, atol=self.rtol * scale, restart=60,
                        maxiter=10, callback=cb, callback_type="pr_norm")
        self.iterations += count[0]
        if info != 0 and np.linalg.norm(A @ x - r) > 100 * self.rtol * scale:
            raise RuntimeError("GMRES did not converge in the tensor solver; use solver='direct'")
        return x

    def to_dofs(self, x):
        return x[self.op.perm]

    def from_dofs(self, x):
        out = np.empty_like(x)
        out[self.op.perm] = x
        return out
