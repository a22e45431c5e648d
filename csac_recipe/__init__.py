"""The training recipe's application code: config validation, builders, checkpoints, loggers,
collectors and the results tool, used by ``recipes/train.py`` and ``recipes/results.py``.

It builds on the library (``torchrl_csac.objectives``, ``torchrl_csac.modules``,
``torchrl_csac.dynamics``, ``torchrl_csac.robots``, ``torchrl_csac.envs``); the library never
imports from here.
"""
