"""Hard-sphere collisions of the channel solver: the ES-BGK model and its discrete Gaussian.

C(f) = nu(y) (G[f] - f) (Holway's ellipsoidal-statistical BGK), G the Gaussian with the local n,
mean velocity u and covariance Lambda = (1 - b) T_iso I + b T, nu = 4 chi n d^2 sqrt(pi T_iso) the
hard-sphere collision frequency with Carnahan-Starling's chi, b = :data:`ffs.theory.ESBGK_B` = 1/5
(so that nu (1 - b) = p / mu of Grad's 13 moments; :mod:`ffs.theory.esbgk`, docs/kinetic.md).

In the moment hierarchy (:mod:`ffs.kinetic.channel_moments`) the collision term of g_ab is
nu (G_ab - g_ab), G_ab(y, v_y) = int v_x^a v_z^b G dv_x dv_z = n N(v_y) E[v_x^a v_z^b | v_y]: given v_y,
(v_x, v_z) is Gaussian with the conditional mean m = (u_x, u_z) + Lambda_(.y) (v_y - u_y) / Lambda_yy and
covariance Lambda_(xz block) - Lambda_(.y) Lambda_(y.) / Lambda_yy. N is the discrete Gaussian of the
v_y cells: exp(eta_0 + eta_1 v + eta_2 v^2) with the eta of each y cell chosen (Newton) so that the
midpoint sums of 1, v_y, v_y^2 give 1, u_y, u_y^2 + Lambda_yy exactly. Then the discrete collision
term conserves, cell by cell, mass, momentum and energy and relaxes every discrete T_ij exactly as
the continuous model: sum_j dv_j v_y^p G_ab = n <v_y^p v_x^a v_z^b>_G for a + b + p <= 2.
Wall units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ffs import theory
from ffs.theory.validation import DENSEST_PACKING

__all__ = ["HardSpheres", "discrete_normal", "gaussian_moments", "collision_frequency", "ORDERS"]

#: The six orders (a, b) of v_x^a v_z^b that G needs (a + b <= 2), lower orders first.
ORDERS = ((0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1))


def _real(x, name, low, high, closed_low=True):
    """A real number (NumPy's included, bool not) within [low, high] (or (low, high])."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {type(x).__name__} {x!r}")
    x = float(x)
    ok = (low <= x if closed_low else low < x) and x <= high
    if not (np.isfinite(x) and ok):
        raise ValueError(f"{name} must lie in {'[' if closed_low else '('}{low:g}, {high:g}], got {x!r}")
    return x


@dataclass(frozen=True)
class HardSpheres:
    """The particles of the collision model: number density (particles per unit volume, N / (lx ly lz),
    never a particle count), diameter d, normal restitution e.

    Only elastic collisions (e = 1) are modelled; e < 1 is refused.

    >>> round(HardSpheres(6.9e-5, 2.682).volume_fraction, 6)    # run 13 of Table 1: phi = 7.0e-4
    0.000697
    """
    number_density: float
    diameter: float
    restitution: float = 1.0

    def __post_init__(self):
        d = _real(self.diameter, "diameter", 0.0, 1e9, closed_low=False)
        n = _real(self.number_density, "number_density", 0.0, np.inf)
        e = _real(self.restitution, "restitution", 0.0, 1.0)
        if n * np.pi * d ** 3 / 6.0 > DENSEST_PACKING:
            raise ValueError(f"number_density {n!r} with diameter {d!r} gives the volume fraction "
                             f"{n * np.pi * d ** 3 / 6.0:.3g} > 0.74 (the densest packing): number_density is "
                             f"particles per unit volume, N / (lx ly lz), not a particle count")
        if e != 1.0:
            raise ValueError(f"restitution must be 1 (elastic): the ES-BGK model here keeps the energy of every "
                             f"collision; inelastic collisions (restitution {e!r}) are not modelled")
        object.__setattr__(self, "number_density", n)
        object.__setattr__(self, "diameter", d)
        object.__setattr__(self, "restitution", e)

    @property
    def volume_fraction(self):
        return self.number_density * np.pi * self.diameter ** 3 / 6.0


def collision_frequency(spheres, local_density, T_iso):
    """nu(y) = 4 chi n d^2 sqrt(pi T_iso) at the local number density (particles per unit volume),
    clipped into the physical range (an intermediate iterate may leave it)."""
    cap = 0.99 * DENSEST_PACKING / (np.pi * spheres.diameter ** 3 / 6.0)
    return theory.hard_sphere_collision_frequency(np.clip(local_density, 0.0, cap), spheres.diameter,
                                                  np.maximum(T_iso, 0.0))


def discrete_normal(grid, mean, var, iterations=30):
    """(ny, nv) N_j = exp(eta_0 + eta_1 s_j + eta_2 s_j^2), s = (v_j - mean) / sqrt(var), whose midpoint
    sums over the v_y cells of ``grid`` give exactly 1, mean and mean^2 + var, per y cell (Newton from
    the continuous Gaussian). var is first clipped into [(min dv / 2)^2, (v_max / 4)^2], the widths the
    cells can represent, dv the width of the cell at the mean (only intermediate iterates on a poorly
    sized grid reach the bounds)."""
    w = grid.weights
    mean = np.clip(mean, -0.5 * grid.faces[-1], 0.5 * grid.faces[-1])
    local = w[np.clip(np.searchsorted(grid.faces, mean) - 1, 0, w.size - 1)]
    var = np.clip(var, (0.5 * local) ** 2, (grid.faces[-1] / 4.0) ** 2)     # what the cells can represent
    sd = np.sqrt(var)[:, None]
    s = (grid.nodes[None, :] - mean[:, None]) / sd
    eta = np.stack([np.full_like(mean, -0.5 * np.log(2.0 * np.pi)), np.zeros_like(mean),
                    np.full_like(mean, -0.5)], -1)                 # in s: the standard normal density
    target = np.array([1.0, 0.0, 1.0])
    powers = np.stack([np.ones_like(s), s, s * s, s ** 3, s ** 4])
    for _ in range(iterations):
        N = np.exp(np.minimum(eta[:, 0:1] + eta[:, 1:2] * s + eta[:, 2:3] * s * s, 700.0))
        m = np.einsum("kij,ij,j->ik", powers, N, w) / sd        # midpoint sums in dv = sd ds
        F = m[:, :3] - target
        if np.max(np.abs(F)) < 1e-14:
            break
        J = np.stack([m[:, k:k + 3] for k in range(3)], 1)
        step = np.linalg.solve(J + 1e-14 * np.eye(3), F[..., None])[..., 0]     # J = 0 where N underflows
        eta = eta - step / np.maximum(1.0, np.max(np.abs(step), axis=1, keepdims=True))   # damped
    bad = ~np.all(np.isfinite(N), axis=1) | (np.max(np.abs(F), axis=1) > 1e-8)
    if np.any(bad):                             # not representable: the normalised cell values
        G = np.exp(-0.5 * (s[bad] - s[bad].min(axis=1, keepdims=True) * 0) ** 2) + 1e-300
        N[bad] = G / (G @ w)[:, None] * sd[bad]
    return N / sd


def gaussian_moments(grid, n, mean, Lam):
    """G_ab (dict (a, b) -> (ny, nv)) of the Gaussian with density n (ny,), mean (ny, 3) and covariance
    Lambda (ny, 3, 3), per y cell, over the v_y cells (module doc)."""
    lyy = Lam[:, 1, 1]
    N = n[:, None] * discrete_normal(grid, mean[:, 1], lyy)
    kx, kz = Lam[:, 0, 1] / lyy, Lam[:, 2, 1] / lyy
    dv = grid.nodes[None, :] - mean[:, 1:2]
    mx = mean[:, 0:1] + kx[:, None] * dv
    mz = mean[:, 2:3] + kz[:, None] * dv
    cxx = (Lam[:, 0, 0] - kx * Lam[:, 0, 1])[:, None]
    czz = (Lam[:, 2, 2] - kz * Lam[:, 2, 1])[:, None]
    cxz = (Lam[:, 0, 2] - kx * Lam[:, 2, 1])[:, None]
    return {(0, 0): N, (1, 0): N * mx, (0, 1): N * mz, (2, 0): N * (cxx + mx * mx), (0, 2): N * (czz + mz * mz),
            (1, 1): N * (cxz + mx * mz)}


def cell_statistics(grid, g):
    """Per y cell: n (ny,), mean (ny, 3) and covariance T (ny, 3, 3) of the six orders ``g``."""
    w, v = grid.weights, grid.nodes
    q = lambda order, p=0: g[order] @ (w * v ** p)   # noqa: E731
    n = q((0, 0))
    mean = np.stack([q((1, 0)), q((0, 0), 1), q((0, 1))], -1) / n[:, None]
    raw = np.empty(n.shape + (3, 3))
    raw[:, 0, 0], raw[:, 1, 1], raw[:, 2, 2] = q((2, 0)), q((0, 0), 2), q((0, 2))
    raw[:, 0, 1] = raw[:, 1, 0] = q((1, 0), 1)
    raw[:, 0, 2] = raw[:, 2, 0] = q((1, 1))
    raw[:, 1, 2] = raw[:, 2, 1] = q((0, 1), 1)
    return n, mean, raw / n[:, None, None] - mean[:, :, None] * mean[:, None, :]


def relaxed_covariance(T):
    """Lambda = (1 - b) T_iso I + b T, T (..., 3, 3)."""
    b = theory.ESBGK_B
    Ti = np.trace(T, axis1=-2, axis2=-1) / 3.0
    return (1.0 - b) * Ti[..., None, None] * np.eye(3) + b * T
