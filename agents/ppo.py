"""Hook for saved Stable-Baselines3 PPO policies: ``agents.make_agent("ppo:PATH", env)``.

The training issue fills in the loading (SB3 PPO zip plus VecNormalize statistics). Until then this
module checks the path and raises a clear error.
"""

from __future__ import annotations

from pathlib import Path


class PPOAgent:
    """Wraps a trained policy behind ``reset()`` / ``act(obs, info)`` (observation only)."""

    def __init__(self, path: str, env):
        self.path = Path(path)
        self.name = f"ppo:{path}"
        if not self.path.exists():
            raise FileNotFoundError(f"PPO policy {str(self.path)!r} does not exist (spec 'ppo:PATH' needs "
                                    f"a saved SB3 PPO .zip, e.g. from train.py)")
        raise NotImplementedError("loading SB3 PPO policies is not implemented yet (training issue): "
                                  f"found {str(self.path)!r} but agents/ppo.py has no loader")

    def reset(self) -> None:  # pragma: no cover - filled in by the training issue
        pass

    def act(self, obs, info):  # pragma: no cover
        raise NotImplementedError


def load_ppo_agent(path: str, env) -> PPOAgent:
    return PPOAgent(path, env)
