"""The loss group's keys reach the loss constructors through their signatures: no key of
``conf/loss/*.yaml`` is silently dropped, and each loss gets exactly the keywords its class takes."""
from __future__ import annotations

import pytest
from recipe_helpers import compose
from torchrl.objectives import SACLoss

from csac_recipe.config import validate
from csac_recipe.envs import make_env
from csac_recipe.losses import RECIPE_LOSS_KEYS, _kwargs, constructor_keywords, make_loss
from csac_recipe.models import make_actor_critic
from torchrl_csac import CSACLoss

NET = {"hidden_sizes": [8], "activation": "relu", "default_policy_scale": 1.0, "scale_lb": 1e-4}
ENVS = {"pendulum": {"task": "Pendulum", "version": "v1", "max_episode_steps": 200, "kwargs": {}},
        "cartpole": {"task": "CartPole", "version": "v1", "max_episode_steps": 500, "kwargs": {}}}
#: What TorchRL's SACLoss has no argument for: the recipe builds CSACLoss at beta=0 when they matter.
META_ONLY = {"alpha_tuning", "meta_lr"}


def test_constructor_keywords_follow_forwarded_kwargs_to_the_base_class():
    assert {"beta", "prior_tau", "num_members"} <= constructor_keywords(CSACLoss)
    assert {"alpha_init", "target_entropy", "deactivate_vmap"} <= constructor_keywords(CSACLoss)
    assert "beta" not in constructor_keywords(SACLoss)


@pytest.mark.parametrize("loss_name, env, extra", [
    ("csac", "pendulum", []), ("csac_paper", "pendulum", []), ("sac", "pendulum", []),
    ("sac", "pendulum", ["population=2"]), ("sac", "pendulum", ["loss.alpha_tuning=meta"]), ("td3", "pendulum", []),
    ("discrete_csac", "cartpole", []), ("discrete_sac", "cartpole", []),
])
def test_every_loss_key_is_a_recipe_key_or_a_keyword_of_the_loss_built(loss_name, env, extra):
    cfg = validate(compose(f"env={env}", f"loss={loss_name}", *extra))
    members = cfg["population"]
    test_env = make_env(ENVS[env], num_envs=members)
    try:
        actor, qvalue, _ = make_actor_critic(NET, test_env, stochastic=loss_name != "td3", members=members)
        loss, _ = make_loss(cfg["loss"], actor, qvalue, test_env.action_spec_unbatched, members=members)
    finally:
        if not test_env.is_closed:
            test_env.close()
    dropped = set(cfg["loss"]) - RECIPE_LOSS_KEYS - constructor_keywords(type(loss))
    assert dropped <= (META_ONLY if type(loss) is SACLoss else set()), dropped
    passed = _kwargs(cfg["loss"], type(loss))
    assert set(passed) <= constructor_keywords(type(loss))
    if loss_name.endswith("csac"):
        assert passed["prior_tau"] == cfg["loss"]["prior_tau"] == loss.prior_tau
