"""precision=bf16: the networks' matmuls in bf16, everything the losses compute in float32.

Pinned here: a :class:`MixedPrecision` network hands back float32 values and gradients close to
its float32 twin's; the CSAC, SAC and TD3 losses built from bf16 networks (single runs and
populations) return float32, finite terms, alpha, beta and the KL, with float32 gradients, within a
stated tolerance of the same losses on float32 networks with the same weights; ``precision=auto``
picks bf16 only where the hardware multiplies bf16; a bf16 run trains, compiled and eager, and saves
float32 parameters."""
from __future__ import annotations

import pytest
import torch
from recipe_helpers import TINY, compose, train_in_process, train_module
from torchrl.modules import MLP

from csac_recipe.checkpoint import load_run
from csac_recipe.config import validate
from csac_recipe.envs import make_env
from csac_recipe.losses import compile_update, loss_terms, make_loss, make_optimizer
from csac_recipe.models import make_actor_critic
from torchrl_csac import modules
from torchrl_csac.modules import EnsembleMLP, MixedPrecision, native_bf16

PENDULUM = {"task": "Pendulum", "version": "v1", "max_episode_steps": 200, "kwargs": {}}
NET = {"hidden_sizes": [64, 64], "activation": "relu", "default_policy_scale": 1.0, "scale_lb": 1e-4}

#: bf16 keeps 8 bits of mantissa (a relative rounding of 2^-9 per value); through two hidden layers
#: and the losses' sums the outputs of these small networks differ from float32 by about 1 %, and
#: the gradients of the actor's output layer, the smallest, by up to about 15 % of their norm.
#: Tolerances: each loss output within 5 % (relative) or 0.05 (absolute), each parameter's gradient
#: within 25 % of the float32 gradient's norm.
OUTPUT_RTOL, OUTPUT_ATOL, GRAD_RTOL = 5e-2, 5e-2, 0.25


def _relative_error(a: torch.Tensor, b: torch.Tensor) -> float:
    return ((a - b).norm() / b.norm().clamp_min(1e-12)).item()


def test_mixed_precision_network_returns_float32_values_and_gradients_close_to_float32():
    torch.manual_seed(0)
    net = MLP(in_features=17, out_features=6, num_cells=[256, 256])
    x = torch.randn(256, 17)
    wrapped = MixedPrecision(net)
    out, ref = wrapped(x), net(x)
    assert out.dtype == torch.float32
    assert _relative_error(out, ref) < 1e-2
    out.square().sum().backward()
    grads = [p.grad.clone() for p in net.parameters()]
    net.zero_grad()
    ref.square().sum().backward()
    for grad, param in zip(grads, net.parameters()):
        assert grad.dtype == torch.float32 and param.dtype == torch.float32
        assert _relative_error(grad, param.grad) < GRAD_RTOL


def test_mixed_precision_runs_the_matmuls_in_bf16():
    seen = []
    net = MLP(in_features=3, out_features=2, num_cells=[8])
    net[0].register_forward_hook(lambda module, args, out: seen.append(out.dtype))
    MixedPrecision(net)(torch.randn(4, 3))
    assert seen == [torch.bfloat16]


def test_mixed_precision_refuses_a_dtype_that_is_not_half_precision():
    with pytest.raises(ValueError, match="bfloat16 or torch.float16"):
        MixedPrecision(MLP(in_features=3, out_features=1, num_cells=[4]), torch.float64)


def _nets_and_loss(loss_name: str, members: int, precision: str, env):
    cfg = validate(compose("env=pendulum", f"loss={loss_name}", f"population={members}"))
    torch.manual_seed(0)  # the wrapper draws no random numbers: both builds get the same weights
    actor, qvalue, _ = make_actor_critic(NET, env, stochastic=loss_name != "td3", members=members,
                                         precision=precision)
    loss, _ = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched, members=members)
    return loss


def _env_and_rollout(members: int, steps: int):
    """Pendulum for ``members`` (closed: it only sizes the networks) and ``steps`` random transitions of
    each member, ``[K, steps]`` for a population and ``[steps]`` for a single run."""
    env = make_env(PENDULUM, num_envs=members, seed=1)
    try:
        torch.manual_seed(1)
        data = env.rollout(steps, break_when_any_done=False)
    finally:
        env.close()
    return env, data if members > 1 else data.reshape(-1)


@pytest.mark.parametrize("loss_name", ["csac", "sac", "td3"])
@pytest.mark.parametrize("members", [1, 3])
def test_bf16_losses_and_gradients_stay_float32_finite_and_close_to_float32(loss_name, members):
    env, batch = _env_and_rollout(members, 64)
    results = {}
    for precision in ("fp32", "bf16"):
        loss = _nets_and_loss(loss_name, members, precision, env)
        if precision == "bf16":
            assert any(isinstance(m, MixedPrecision) for m in loss.actor_network.modules())
            assert any(isinstance(m, MixedPrecision) for m in loss.qvalue_network.modules())
        torch.manual_seed(2)
        out = loss(batch.clone())
        torch.stack([out[k] for k in loss_terms(out)]).sum().backward()
        grads = {name: p.grad for name, p in loss.named_parameters() if p.grad is not None}
        results[precision] = out.detach(), grads
    (out32, grads32), (out16, grads16) = results["fp32"], results["bf16"]
    checked = [k for k in ("alpha", "beta", "kl", "entropy") if k in out16.keys()]
    for key in [*loss_terms(out16), *checked]:
        assert out16[key].dtype == torch.float32, key
        assert torch.isfinite(out16[key]).all(), key
        torch.testing.assert_close(out16[key], out32[key], rtol=OUTPUT_RTOL, atol=OUTPUT_ATOL, msg=key)
    if loss_name == "csac":
        assert {"alpha", "beta", "kl"} <= set(checked)
    assert len(grads16) == len(grads32) > 0
    # The same parameters in the same order; the bf16 names carry the wrapper's "module." level.
    for (name16, g16), (name32, g32) in zip(grads16.items(), grads32.items()):
        assert g16.dtype == torch.float32 and torch.isfinite(g16).all(), name16
        assert g16.shape == g32.shape, (name16, name32)
        if g32.norm() > 1e-6:
            assert _relative_error(g16, g32) < GRAD_RTOL, (name16, _relative_error(g16, g32))


@pytest.mark.parametrize("avx512_bf16, amx, expected", [(False, False, "fp32"), (True, False, "bf16"),
                                                         (False, True, "bf16")])
def test_auto_precision_is_bf16_only_where_the_cpu_multiplies_bf16(monkeypatch, avx512_bf16, amx, expected):
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx)
    assert validate(compose("env=pendulum", "device=cpu", "precision=auto"))["precision"] == expected
    assert modules.native_bf16("cpu") is (expected == "bf16")


def test_auto_precision_on_cuda_needs_a_device_with_native_bf16(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda including_emulation=True: including_emulation)
    assert not native_bf16("cuda")
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda including_emulation=True: True)
    assert native_bf16("cuda:0") and native_bf16("auto")


def test_precision_refuses_an_unknown_value_in_one_line():
    from csac_recipe.config import ConfigError

    with pytest.raises(ConfigError, match=r"precision=.*'fp32', 'bf16', 'auto'"):
        validate(compose("env=pendulum", "precision=fp16"))


@pytest.mark.timeout(300)
def test_bf16_run_trains_and_saves_float32_parameters(tmp_path):
    summary = train_in_process(tmp_path, *TINY, "precision=bf16", "population=2")
    assert summary["frames"] == 400 and summary["updates"] > 0
    assert summary["last_eval_return"] is not None
    loss, cfg = load_run(tmp_path / "checkpoints")
    assert cfg["precision"] == "bf16"
    assert any(isinstance(m, MixedPrecision) and isinstance(m.module, EnsembleMLP)
               for m in loss.actor_network.modules())
    assert all(p.dtype == torch.float32 for p in loss.parameters())


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("members", [1, 3])
def test_compiled_bf16_update_matches_eager_bf16(members):
    """The compiled update over bf16 networks: float32, finite, close to the eager bf16 update
    (inductor fuses the casts with the neighbouring elementwise work, so roundings may differ),
    and no recompilation after the first step."""
    import torch._dynamo.config as dynamo_config
    import torch._inductor.config as inductor_config

    make_update = train_module().make_update
    env, data = _env_and_rollout(members, 200)
    cfg = validate(compose("env=pendulum", "loss=csac", f"population={members}", "compile.enabled=true"))
    updates = []
    for compiled in (False, True):
        torch.manual_seed(0)
        actor, qvalue, _ = make_actor_critic(NET, env, members=members, precision="bf16", compiled=compiled)
        loss, target_updater = make_loss(cfg["loss"], actor, qvalue, env.action_spec_unbatched, members=members)
        update = make_update(loss, make_optimizer(cfg["optim"], loss), target_updater)
        updates.append(compile_update(update, cfg["compile"], loss) if compiled else update)
    old = inductor_config.fallback_random, dynamo_config.error_on_recompile
    inductor_config.fallback_random = True
    try:
        for step in range(3):
            batch = data[..., step * 64:(step + 1) * 64]
            outs = []
            for i, update in enumerate(updates):
                torch.manual_seed(step)
                dynamo_config.error_on_recompile = step > 0 and i == 1
                outs.append(update(batch.clone()))
            eager, compiled = outs
            for key in loss_terms(compiled):
                assert compiled[key].dtype == torch.float32 and torch.isfinite(compiled[key]).all()
                torch.testing.assert_close(compiled[key], eager[key], rtol=OUTPUT_RTOL, atol=OUTPUT_ATOL, msg=key)
    finally:
        inductor_config.fallback_random, dynamo_config.error_on_recompile = old
