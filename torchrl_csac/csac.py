# Kept for old imports (torchrl_csac.csac.CSACLoss); use `from torchrl_csac import CSACLoss`.
from torchrl_csac.objectives.csac import CSACLoss  # noqa: F401
