"""The case table1:N:x1000: 1000 times the particles of run N at its phi, d and tau_v."""
import math

import pytest

from ffs import cases


def _phi(cfg):
    return cfg.n_particles * math.pi * cfg.diameter ** 3 / 6.0 / (cfg.lx * cfg.ly * cfg.lz)


@pytest.mark.parametrize("run", [13, 1])
def test_x1000_keeps_phi_d_tau_v_and_grows_the_box_in_x_and_z(run):
    base = cases.case_config(f"table1:{run}")
    big = cases.case_config(f"table1:{run}:x1000")
    assert big.n_particles == 1000 * base.n_particles
    assert (big.diameter, big.tau_v, big.ly, big.profile) == (base.diameter, base.tau_v, base.ly, base.profile)
    assert big.lx / base.lx == pytest.approx(math.sqrt(1000.0), rel=1e-14)
    assert big.lz / base.lz == pytest.approx(math.sqrt(1000.0), rel=1e-14)
    assert _phi(big) == pytest.approx(_phi(base), rel=1e-12)
    assert (big.warmup, big.sample, big.threads) == (base.warmup, base.sample, 2)


def test_x1000_is_a_variant_of_every_group():
    assert cases.expand_cases(["table1:12-13:x1000"]) == ["table1:12:x1000", "table1:13:x1000"]
    assert cases.case_stem("table1:13:x1000") == "table1_13_x1000"
