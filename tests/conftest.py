"""Shared test setup: one compiled reset/step per task family for the whole session.

MJX compiles take 10-60 s each on a 2-core CPU, so every env test draws its jitted functions from the
session-scoped `family_env` cache, and JAX's persistent compilation cache keeps them across runs
(`MJX_MAML_JAX_CACHE`, default ~/.cache/mjx_maml/jax).
"""

from __future__ import annotations

import functools

import envs
import jax
import pytest

# The XLA:CPU flags and JAX's persistent compilation cache, before any test starts JAX's backends.
envs.runtime.configure()

BATCH = 20  # tasks per family in the env tests (the scripted-policy test uses 20 variants)

# Families whose physics (step) the default suite compiles: each costs ~1 min of compile on a 2-core
# CPU. Every other family is covered by default through its reward, reset and task-vector tests, and
# its stepping tests (random/extreme actions, determinism, goal switch, scripted policy) are `slow`.
CORE_TASKS = ("reach-v3", "push-v3", "sweep-into-v3", "handle-pull-v3", "drawer-close-v3")


def stepping_params(names):
    """pytest params over task families, with the non-core families' stepping tests marked slow."""
    return [name if name in CORE_TASKS else pytest.param(name, marks=pytest.mark.slow) for name in names]


class FamilyEnv:
    """A family's VectorEnv of BATCH envs with its jitted reset and step (compiled once per session)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.vector = envs.VectorEnv((name,), BATCH)
        self.reset = jax.jit(self.vector.reset)
        self.step = jax.jit(self.vector.step)


@functools.lru_cache(maxsize=None)
def family_env(name: str) -> FamilyEnv:
    return FamilyEnv(name)


@pytest.fixture(scope="session")
def get_family_env():
    return family_env
