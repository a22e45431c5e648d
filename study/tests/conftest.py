"""The study's checks reuse the product tests' helpers (``tests/``) and their fixed global seed."""
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)
