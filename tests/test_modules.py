"""The reusable modules of ``torchrl_csac.modules``."""
import math

import pytest
import torch

from torchrl_csac.modules import TanhLogStdNormalParams


def test_tanh_log_std_keeps_the_scale_inside_its_bounds_for_any_input():
    params = TanhLogStdNormalParams(-5.0, 2.0)
    x = torch.cat([torch.full((1, 4), -1e4), torch.full((1, 4), 1e4), torch.randn(64, 4) * 30])
    loc, scale = params(x)
    assert loc.shape == scale.shape == (66, 2)
    assert torch.equal(loc, x[:, :2])
    assert (scale >= math.exp(-5.0)).all() and (scale <= math.exp(2.0)).all()
    torch.testing.assert_close(scale[0], torch.full((2,), math.exp(-5.0)))
    torch.testing.assert_close(scale[1], torch.full((2,), math.exp(2.0)))


def test_tanh_log_std_at_zero_input_is_the_geometric_middle_of_the_bounds():
    _, scale = TanhLogStdNormalParams(-5.0, 2.0)(torch.zeros(3, 6))
    torch.testing.assert_close(scale, torch.full((3, 3), math.exp(-1.5)))


def test_tanh_log_std_matches_its_formula_and_passes_gradients():
    x = torch.randn(5, 8, requires_grad=True)
    loc, scale = TanhLogStdNormalParams(-4.0, 1.0)(x)
    expected = torch.exp(-4.0 + 2.5 * (torch.tanh(x[:, 4:]) + 1))
    torch.testing.assert_close(scale, expected)
    (loc.sum() + scale.sum()).backward()
    assert torch.equal(x.grad[:, :4], torch.ones(5, 4))
    torch.testing.assert_close(x.grad[:, 4:], expected * 2.5 * (1 - torch.tanh(x[:, 4:].detach()) ** 2))


def test_tanh_log_std_rejects_empty_bounds():
    with pytest.raises(ValueError, match="low < high"):
        TanhLogStdNormalParams(2.0, 2.0)


# Gaussians with one mode near tanh(loc), modes pushed towards a bound, two symmetric modes
# (loc 0, scale 1.5), and narrow ones.
_MODE_CASES = [(0.0, 0.3), (0.0, 1.5), (0.5, 1.2), (2.0, 0.05), (-3.0, 0.5), (0.3, 0.8), (-0.2, 0.71), (1.0, 0.01)]


@pytest.mark.parametrize("loc,scale", _MODE_CASES)
def test_tanh_normal_mode_is_the_peak_of_torchrls_tanhnormal_density(loc, scale):
    """Against a brute-force grid of 400k actions scored by TorchRL's own TanhNormal.log_prob: the
    found action is as likely as the grid's best, and where the mode is unique, at it."""
    from torchrl.modules import TanhNormal

    from torchrl_csac.modules import tanh_normal_mode

    dist = TanhNormal(torch.tensor([loc], dtype=torch.float64), torch.tensor([scale], dtype=torch.float64),
                      low=-1.0, high=1.0, tanh_loc=False)
    grid = torch.linspace(-1 + 1e-7, 1 - 1e-7, 400_001, dtype=torch.float64).unsqueeze(-1)
    log_p = dist.log_prob(grid)
    mode = tanh_normal_mode(torch.tensor([loc], dtype=torch.float64), torch.tensor([scale], dtype=torch.float64))
    assert dist.log_prob(mode.reshape(1, 1)).item() >= log_p.max().item() - 1e-5
    if loc != 0.0:  # a unique mode
        assert abs(mode.item() - grid[log_p.argmax()].item()) < 1e-4


def test_tanh_normal_mode_of_a_narrow_policy_is_tanh_of_its_mean_and_of_a_wide_one_is_not():
    from torchrl_csac.modules import tanh_normal_mode

    loc = torch.linspace(-2, 2, 9)
    torch.testing.assert_close(tanh_normal_mode(loc, torch.full_like(loc, 1e-3)), torch.tanh(loc), atol=1e-5, rtol=0)
    # A wide policy piles its density towards the bound on the side of its mean.
    wide = tanh_normal_mode(torch.tensor([0.3]), torch.tensor([1.2]))
    assert wide.item() > 0.99 > torch.tanh(torch.tensor(0.3)).item()


def test_tanh_normal_mode_module_maps_the_mode_into_the_action_bounds_elementwise():
    from torchrl_csac.modules import TanhNormalMode, tanh_normal_mode

    low, high = torch.tensor([-2.0, 0.0, -1.0]), torch.tensor([2.0, 4.0, 1.0])
    loc, scale = torch.randn(5, 3), torch.rand(5, 3) + 0.05
    action = TanhNormalMode(low, high)(loc, scale)
    torch.testing.assert_close(action, low + (high - low) * (tanh_normal_mode(loc, scale) + 1) / 2)
    assert ((action >= low) & (action <= high)).all()
