"""Input checks shared by ffs.theory and ffs.kinetic: every error names the argument and the reason."""
import numpy as np


def finite(x, name):
    """Return ``x`` as a float array after checking it is finite."""
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return a


def positive(x, name):
    """Return ``x`` as a float array after checking it is finite and > 0."""
    a = finite(x, name)
    if np.any(a <= 0):
        raise ValueError(f"{name} must be > 0, got {x!r}")
    return a


def nonnegative(x, name):
    """Return ``x`` as a float array after checking it is finite and >= 0."""
    a = finite(x, name)
    if np.any(a < 0):
        raise ValueError(f"{name} must be >= 0, got {x!r}")
    return a


def symmetric_matrix(D, name, semidefinite=False, dims=(1, 2, 3)):
    """Check that ``D`` is an (n, n) symmetric positive (semi-)definite matrix.

    Positive definiteness is tested by the leading principal minors (Sylvester's
    criterion), and the error says which minor fails; semi-definiteness by the
    eigenvalues, with a tolerance of 1e-12 relative to the largest entry.
    """
    a = np.array(D, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] not in dims:
        raise ValueError(f"{name} must be a square (n, n) array with n in {dims}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    scale = max(np.max(np.abs(a)), np.finfo(float).tiny)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * scale):
        i, j = np.unravel_index(np.argmax(np.abs(a - a.T)), a.shape)
        raise ValueError(f"{name} must be symmetric: {name}[{i},{j}] = {a[i, j]!r} but {name}[{j},{i}] = {a[j, i]!r}")
    a = 0.5 * (a + a.T)
    if semidefinite:
        w = np.linalg.eigvalsh(a)
        if w[0] < -1e-12 * scale:
            raise ValueError(f"{name} must be positive semi-definite: it has the eigenvalue {w[0]:.6g} < 0")
        return a
    for k in range(1, a.shape[0] + 1):
        minor = np.linalg.det(a[:k, :k])
        if not minor > 0:
            raise ValueError(
                f"{name} must be positive definite: its leading principal minor of order {k} "
                f"(det {name}[:{k}, :{k}]) is {minor:.6g} <= 0"
            )
    return a


#: Volume fraction of the densest packing of equal spheres, pi / sqrt(18).
DENSEST_PACKING = 0.7405


def number_density_of_spheres(number_density, d):
    """Return ``number_density`` (particles per unit volume) after checking it is > 0 and that
    its volume fraction number_density pi d^3 / 6 is at most 0.74: a larger value is
    impossible for hard spheres, and usually a particle count passed by mistake."""
    n = positive(number_density, "number_density")
    phi = n * np.pi * np.asarray(d, dtype=float) ** 3 / 6.0
    if np.any(phi > DENSEST_PACKING):
        worst = float(np.max(phi))
        raise ValueError(f"number_density {number_density!r} with d = {d!r} gives the volume fraction "
                         f"{worst:.3g} > 0.74 (the densest packing of spheres): number_density is particles "
                         f"per unit volume, N / (lx ly lz), not a particle count")
    return n
