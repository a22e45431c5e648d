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
