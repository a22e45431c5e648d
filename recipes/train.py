"""Train CSAC (or the SAC / TD3 baselines) with TorchRL: ``python recipes/train.py``.

Defaults: CSAC on HalfCheetah-v4, 2x256 MLPs, Adam 3e-4 (critics 1e-3), batch 256, gamma 0.995,
1e6 replay, one update per env step after 5000 random frames. Everything is a Hydra override, e.g.

    python recipes/train.py loss=sac env=hopper seed=1
    python recipes/train.py env=pendulum total_frames=20000 collector.init_random_frames=1000
    python recipes/train.py resume=outputs/.../checkpoints
    python recipes/train.py -m loss.beta=0,0.01,0.1 seed=0,1,2
    python recipes/train.py loss=sac population=5      # seeds 0-4 in one process

The installed package gives the same command line as ``csac-train``. The loop is
``csac_recipe.training.train`` (explicit rather than TorchRL's SACTrainer; docs/recipe.md
says why).
"""
from csac_recipe.training import CONF_DIR, NonFiniteLoss, cli, first_non_finite, make_update, train

__all__ = ["CONF_DIR", "NonFiniteLoss", "first_non_finite", "make_update", "train"]

if __name__ == "__main__":
    cli()
