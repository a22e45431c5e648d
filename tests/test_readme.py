"""The README's CSACLoss example runs as written and learns Pendulum."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

README = Path(__file__).resolve().parents[1] / "README.md"

# A uniformly random policy scores about -1200 per 200-step Pendulum episode (mean over 5 episodes
# rarely above -1000); a policy that swings up and balances scores -100 to -400. -600 over five
# deterministic episodes therefore means the pendulum is being swung up and held, not luck.
LEARNED_RETURN = -600.0


def readme_example() -> str:
    match = re.search(r"<!-- readme-example:start -->\s*```python\n(.*?)```", README.read_text(), re.S)
    assert match, "README.md lost its example block"
    return match.group(1)


@pytest.mark.slow
@pytest.mark.timeout(1200)
@pytest.mark.filterwarnings("ignore")
def test_readme_example_learns_pendulum_within_5000_frames():
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(readme_example(), str(README), "exec"), namespace)
    env, actor = namespace["env"], namespace["actor"]
    env.set_seed(123)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        returns = [env.rollout(200, actor)["next", "reward"].sum().item() for _ in range(5)]
    assert sum(returns) / 5 > LEARNED_RETURN, returns
    # one update per frame from the batch that fills the buffer to 1000 frames (the 5th of 200) on
    assert namespace["loss"].prior_updates == namespace["TOTAL_FRAMES"] - 4 * 200
