"""The identity of a run: member seeds, and the hash that names a configuration.

Member seeds (scheme :data:`SEED_SCHEME`): member k of a case runs with the seed drawn by
``numpy.random.SeedSequence([base seed, case key, k])``, the case key being the first 8 bytes
of the SHA-256 of the case name (:func:`case_key`); so two cases, or two members, never share
a random stream, and member 0 is the same whatever the number of members.

:func:`config_hash` is the SHA-256 of the configuration's TOML text, of the flow's tables (so a
changed profile file is a changed configuration) and of the package version: it identifies a
finished result file and the run a checkpoint belongs to.
"""
from __future__ import annotations

import hashlib

import numpy as np

from ffs.particles._files.io import package_version
from ffs.particles.convert import count, integer
from ffs.particles.engine.params import SEED_LIMIT

from .config import SimulationConfig

__all__ = ["SEED_SCHEME", "METADATA_VERSION", "config_hash", "case_key", "member_seed", "key_name",
           "ensemble_configs", "member_metadata"]

#: How member seeds are drawn; stored in every member file's metadata as ``seed_scheme``.
SEED_SCHEME = "ffs.member-seed/1: SeedSequence([base_seed, case_key, member]), first uint64 >> 1"
#: Version of the metadata of member files: 2 adds case_key, member, base_seed and seed_scheme
#: (1: member k ran with seed base_seed + k).
METADATA_VERSION = 2


def config_hash(cfg, version=None):
    """SHA-256 (hex) of the configuration's TOML text without ``checkpoint_every`` (results do
    not depend on it), the flow's tables (the content of a profile file, not only its path)
    and the package ``version`` (default: the installed ffs)."""
    version = package_version("ffs") if version is None else version
    if cfg.checkpoint_every is not None:
        cfg = cfg.replace(checkpoint_every=None)
    h = hashlib.sha256(f"{cfg.to_toml()}\n# ffs {version}\n".encode("utf-8"))
    for table in cfg.flow.tables():
        h.update(repr(table.shape).encode("ascii") + table.astype("<f8").tobytes())
    return h.hexdigest()


def case_key(case):
    """The stable 64-bit integer key of a case name: the first 8 bytes (big-endian) of the
    SHA-256 of its UTF-8 text; the same on every machine and in every Python run."""
    if not isinstance(case, str) or not case:
        raise ValueError(f"case must be a non-empty string, got {case!r}")
    return int.from_bytes(hashlib.sha256(case.encode("utf-8")).digest()[:8], "big")


def member_seed(base_seed, case, member):
    """The seed of member ``member`` of case ``case`` (scheme :data:`SEED_SCHEME`): the first
    64-bit word of ``SeedSequence([base_seed, case_key(case), member])``, halved into [0, 2**63)."""
    base_seed = integer("base_seed", base_seed, lo=0, hi=SEED_LIMIT - 1)
    member = integer("member", member, lo=0)
    words = np.random.SeedSequence([base_seed, case_key(case), member]).generate_state(1, dtype=np.uint64)
    return int(words[0]) >> 1


def key_name(cfg, case):
    """The text a case key is drawn from: the case name, or for an unnamed configuration its
    TOML text with the seed set to 0."""
    return case if case is not None else cfg.replace(seed=0).to_toml()


def ensemble_configs(cfg, n_ensembles, case=None):
    """The member configurations of a case: member k gets :func:`member_seed` (cfg.seed, case, k).

    ``case`` names the case (``table1:13``, a TOML file's stem); None keys the members on the
    configuration's TOML text with the seed set to 0.
    """
    if not isinstance(cfg, SimulationConfig):
        raise TypeError(f"cfg must be a SimulationConfig, got {type(cfg).__name__}")
    n_ensembles = count("n_ensembles", n_ensembles)
    name = key_name(cfg, case)
    return [cfg.replace(seed=member_seed(cfg.seed, name, k)) for k in range(n_ensembles)]


def member_metadata(cfg, case, member, base_seed):
    """The metadata that identifies member ``member`` of a case (its ``cfg`` the member's own):
    the case, the member, and how its seed was drawn."""
    meta = {} if case is None else {"case": case}
    if member is not None and base_seed is not None:
        meta.update(member=int(member), base_seed=int(base_seed), case_key=case_key(key_name(cfg, case)),
                    seed_scheme=SEED_SCHEME, metadata_version=METADATA_VERSION)
    return meta
