"""solve_channel refuses bad input before any work, naming the argument and the reason (one test per rule)."""
import numpy as np
import pytest

from ffs import kinetic
from ffs.kinetic import channel_moments


class Uniform:
    ly = 10.0

    def __init__(self, D):
        self.D = D

    def mean_velocity(self, y):
        return np.zeros_like(y)

    def diffusion(self, y):
        return np.broadcast_to(np.asarray(self.D, dtype=object) if np.asarray(self.D).dtype.kind in "UO"
                               else np.asarray(self.D, float), np.shape(y) + np.shape(self.D))


GOOD = Uniform(0.05 * np.eye(3))


@pytest.fixture(autouse=True)
def no_work(monkeypatch):
    """Any solve is work: the checks must come first."""
    def refuse(*a, **k):
        raise AssertionError("solve started before the input was checked")
    monkeypatch.setattr(channel_moments, "solve_hierarchy", refuse)


def test_diffusion_not_positive_semidefinite():
    D = np.diag([0.1, 0.1, 0.1])
    D[0, 1] = D[1, 0] = 0.2                      # D_xy^2 > D_xx D_yy
    with pytest.raises(ValueError, match=r"D\(y\).*positive semi-definite"):
        kinetic.solve_channel(Uniform(D), 2.0)


def test_tau_v_as_text():
    with pytest.raises(ValueError, match="tau_v must be a real number, got str"):
        kinetic.solve_channel(GOOD, "2")


def test_tau_v_as_bool():
    with pytest.raises(ValueError, match="tau_v must be a real number, got bool"):
        kinetic.solve_channel(GOOD, True)


def test_bins_as_bool():
    with pytest.raises(ValueError, match="bins must be an integer, got bool"):
        kinetic.solve_channel(GOOD, 2.0, bins=True)


def test_bins_too_many():
    with pytest.raises(ValueError, match=r"bins must lie in \[1, 100000\]"):
        kinetic.solve_channel(GOOD, 2.0, bins=10 ** 9)


def test_diffusion_not_numeric():
    with pytest.raises(ValueError, match=r"diffusion\(y\) \(the tensor D\) must return numbers"):
        kinetic.solve_channel(Uniform([["a"]]), 2.0)


def test_tau_v_near_underflow():
    with pytest.raises(ValueError, match=r"tau_v must be a finite number in \[1e-06, 1e\+09\]"):
        kinetic.solve_channel(GOOD, 1e-300)


def test_numpy_integers_count_as_integers(monkeypatch):
    monkeypatch.undo()                          # this one solves
    prof = kinetic.solve_channel(GOOD, np.int64(2), bins=np.int32(5), y_cells=np.int16(8), v_cells=np.int64(40),
                                 v_grading=5.0, v_switch=np.inf)
    assert prof.sizes["y"] == 5
    assert np.allclose(prof.moment_yy, 0.1, rtol=1e-5)     # tau_v D: Scharfetter-Gummel is exact for it
