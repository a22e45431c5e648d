"""The recipe's config check: its cost, and what a wrong value prints.

1. ``validate()`` on composed configs (three env/loss choices), median over repeats, for this tree
   and for each ``--tree`` (another checkout, e.g. one before the pydantic declaration), each in
   its own subprocess so that both import their own code.
2. What a wrong type prints: this recipe's one line, against the message Hydra gives when the same
   key is a typed structured-config node (the alternative the declaration did not take).

    python benchmarks/bench_config.py [--tree /path/to/other/checkout] [--repeats 200]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHOICES = [["env=pendulum"], ["env=hopper", "loss=sac"], ["env=halfcheetah", "loss=td3", "collector=multi_sync"]]


def time_validate(tree: Path, repeats: int) -> dict[str, float]:
    """Milliseconds per ``validate()`` of each choice, in this process, for ``tree``'s code."""
    sys.path.insert(0, str(tree))
    from hydra import compose, initialize_config_dir

    if (tree / "csac_recipe").is_dir():
        from csac_recipe.config import register, validate
    else:  # a checkout from before the recipe was its own package, and had a schema module
        from torchrl_csac.recipe.config import validate
        from torchrl_csac.recipe.schema import register
    assert Path(sys.modules[validate.__module__].__file__).is_relative_to(tree), "imported another tree's code"
    register()
    out = {}
    with initialize_config_dir(str(tree / "conf"), version_base="1.3"):
        for overrides in CHOICES:
            cfg = compose("config", overrides=overrides)
            validate(cfg)  # warm: the env registry, imports
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                validate(cfg)
                times.append(time.perf_counter() - start)
            out[" ".join(overrides)] = statistics.median(times) * 1e3
    return out


_TYPED = """
from dataclasses import dataclass, field
import hydra
from hydra.core.config_store import ConfigStore

@dataclass
class Loss:
    beta: float = 0.01

@dataclass
class Config:
    loss: Loss = field(default_factory=Loss)

ConfigStore.instance().store(name="config", node=Config)
hydra.main(version_base=None, config_name="config")(lambda cfg: None)()
"""


def wrong_value_messages() -> dict[str, str]:
    """stderr of ``loss.beta=abc``: the recipe, and a typed structured config of the same key."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with tempfile.TemporaryDirectory() as folder:
        recipe = subprocess.run([sys.executable, str(ROOT / "recipes" / "train.py"), "loss.beta=abc",
                                 f"hydra.run.dir={folder}/run"], cwd=folder, env=env, capture_output=True,
                                text=True, timeout=300)
        typed = subprocess.run([sys.executable, "-c", _TYPED, "loss.beta=abc"], cwd=folder, env=env,
                               capture_output=True, text=True, timeout=300)
    keep = lambda text: [line for line in text.splitlines() if line.strip() and "Warning" not in line]  # noqa: E731
    return {"recipe (pydantic declaration)": keep(recipe.stderr)[-1:], "typed structured config": keep(typed.stderr)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", default=[], help="another checkout to time (repeatable)")
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(time_validate(Path(args.one), args.repeats)))
        return
    trees = [ROOT, *map(Path, args.tree)]
    print(f"validate() per composed config, ms (median of {args.repeats})")
    rows = {}
    for tree in trees:
        proc = subprocess.run([sys.executable, __file__, "--one", str(tree), "--repeats", str(args.repeats)],
                              capture_output=True, text=True, check=True, cwd=tree)
        rows[tree] = json.loads(proc.stdout.splitlines()[-1])
    names = {ROOT: "this tree", **{Path(t): t for t in args.tree}}
    print(f"{'config':<55}" + "".join(f"{names[t]:>22}" for t in trees))
    for choice in rows[ROOT]:
        print(f"{choice:<55}" + "".join(f"{rows[t][choice]:>22.2f}" for t in trees))
    print("\nloss.beta=abc prints:")
    for source, lines in wrong_value_messages().items():
        print(f"- {source} ({len(lines)} lines):")
        for line in lines:
            print(f"    {line}")


if __name__ == "__main__":
    main()
