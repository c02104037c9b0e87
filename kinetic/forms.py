"""Weak forms of the velocity-space Fokker-Planck equation: eq. (2.3) with the shear term of eq. (2.1).

In conservative form df/dt = -div_v J with the probability flux

    J = b f - D grad_v f,   b(v) = -(v - u) / tau_v - shear_rate v_y e_x,

which is (1/tau_v) div((v - u) f) + D_ij d2f/dv_i dv_j + shear_rate d(v_y f)/dv_x.
Multiplying by a test function g and integrating by parts with the natural boundary
condition J . n = 0 (no probability leaves the truncated domain) gives

    d/dt (f, g) = -k(f, g),   k(f, g) = (D grad f, grad g) - (b f, grad g).

With g = 1 the right side vanishes identically, so the discrete mass 1^T M f is
conserved to round-off by any time-stepper that is a linear combination of M and K.
Sign of the shear term: the particle dynamics dv'_x = -shear_rate v'_y dt + ... has the
drift component -shear_rate v_y along x, whose Fokker-Planck term is
-d/dv_x(-shear_rate v_y f) = +shear_rate d(v_y f)/dv_x, as in eq. (2.1) moved to the right.

Wall units; index 0 = x, 1 = y, 2 = z.
"""
import numpy as np
from skfem import BilinearForm, Functional


@BilinearForm
def mass(f, g, w):
    """(f, g)."""
    return f * g


def drift(x, tau_v, shear_rate, u):
    """b(v) = -(v - u) / tau_v - shear_rate v_y e_x at quadrature points x of shape (n, ...)."""
    b = -(x - np.reshape(u, (-1,) + (1,) * (x.ndim - 1))) / tau_v
    if shear_rate != 0.0:
        b[0] = b[0] - shear_rate * x[1]
    return b


def fokker_planck(tau_v, D, shear_rate=0.0, u=None):
    """The bilinear form k(f, g) = (D grad f, grad g) - (b f, grad g) of the module doc."""
    D = np.asarray(D, dtype=float)
    n = D.shape[0]
    u = np.zeros(n) if u is None else np.asarray(u, dtype=float)

    @BilinearForm
    def k(f, g, w):
        b = drift(w.x, tau_v, shear_rate, u)
        out = 0.0
        for i in range(n):
            out = out - b[i] * f * g.grad[i]
            for j in range(n):
                if D[i, j] != 0.0:
                    out = out + D[i, j] * f.grad[j] * g.grad[i]
        return out

    return k


@Functional
def _moment0(w):
    return w["f"]


def moment(power):
    """Functional int v^power f dv for a multi-index ``power`` (tuple of n ints)."""

    @Functional
    def m(w):
        out = w["f"]
        for k, p in enumerate(power):
            if p:
                out = out * w.x[k] ** p
        return out

    return m


@Functional
def squared_difference(w):
    """int (f - f_ref)^2 dv (the reference sampled at the quadrature points)."""
    return (w["f"] - w["ref"]) ** 2


@Functional
def squared(w):
    return w["ref"] ** 2
