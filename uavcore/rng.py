"""Explicit randomness helpers: no global RNG is used anywhere in uavcore."""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.SeedSequence | np.random.Generator | None

__all__ = ["SeedLike", "as_generator", "as_seed_sequence", "seed_repr", "spawn_seeds"]


def as_seed_sequence(seed: SeedLike) -> np.random.SeedSequence:
    """Normalise ``seed`` (int, SeedSequence or None) into a :class:`numpy.random.SeedSequence`.

    A Generator is not accepted here since its state cannot be turned back into a seed.
    """
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        msg = f"seed must be a non-negative int or numpy.random.SeedSequence, got {type(seed).__name__}"
        raise TypeError(msg)
    if seed < 0:
        msg = f"seed must be non-negative, got {seed}"
        raise ValueError(msg)
    return np.random.SeedSequence(int(seed))


def as_generator(seed: SeedLike) -> np.random.Generator:
    """Return a :class:`numpy.random.Generator` for ``seed`` (a Generator is passed through)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(as_seed_sequence(seed))


def spawn_seeds(master: SeedLike, n: int) -> list[np.random.SeedSequence]:
    """Derive ``n`` independent child seeds from one master seed (for sweeps)."""
    return as_seed_sequence(master).spawn(n)


def seed_repr(seed: SeedLike) -> int | str | None:
    """A JSON-friendly description of a seed (for records)."""
    if seed is None or isinstance(seed, (int, np.integer)):
        return None if seed is None else int(seed)
    if isinstance(seed, np.random.SeedSequence):
        return f"SeedSequence(entropy={seed.entropy}, spawn_key={tuple(seed.spawn_key)})"
    return repr(seed)
