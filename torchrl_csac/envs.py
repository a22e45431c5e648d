"""Episode transforms shared by every environment builder of the package.

:func:`transformed` puts a TorchRL env behind ``InitTracker`` (marks the first step of each
episode), ``StepCounter`` (episode length, and a *truncation* at ``max_episode_steps``),
``DoubleToFloat`` (MuJoCo observations are float64) and ``RewardSum`` (the episode return).
Time limits are truncations: ``terminated`` stays false, and SAC-family losses bootstrap on
``terminated`` only.
"""
from __future__ import annotations

from torchrl.envs import Compose, DoubleToFloat, EnvBase, InitTracker, RewardSum, StepCounter, TransformedEnv

__all__ = ["transformed"]


def transformed(base: EnvBase, max_episode_steps: int, *first, seed: int | None = None) -> TransformedEnv:
    """``base`` with the package's episode transforms (after the env-specific ``first`` ones), seeded."""
    env = TransformedEnv(
        base,
        Compose(*first, InitTracker(), StepCounter(max_steps=max_episode_steps), DoubleToFloat(), RewardSum()),
    )
    if seed is not None:
        env.set_seed(int(seed))
    return env
