"""Evaluate trained checkpoints over a grid of dynamics: friction scale x a body's mass scale.

Each grid point sets the global friction (every geom's ``geom_friction``) and one named body's
``body_mass`` of the evaluation env's MuJoCo models to multiples of their nominal values
(:class:`~torchrl_csac.dynamics.ModelScaler`), seeds the env with the point's seed and plays the
deterministic policy for ``episodes`` episodes, the members of a population stepped together on
the batched env, as the recipe's own evaluation does. Point ``p`` (in :meth:`Grid.points` order)
is seeded with ``seed + p`` for every checkpoint, so all arms meet the same initial states at
the same point: the comparison is paired. At scales of 1.0 a point is the ordinary evaluation
(:func:`~csac_recipe.evaluation.evaluate_checkpoint`) with that seed.

    rows = evaluate_grid("RUN/checkpoints", PRESETS["rrls-halfcheetah-2d"].grid, episodes=1)
    write_grid_csv(rows, "robustness/robustness.csv")
    write_robustness(rows, "robustness", baseline="sac")

The command line is ``recipes/robustness.py``; docs/robustness.md describes the outputs.
"""
from __future__ import annotations

import csv
import math
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from csac_recipe.errors import StartupError

__all__ = [
    "CSV_COLUMNS", "Grid", "PRESETS", "Preset", "evaluate_grid", "member_scores", "arm_summary",
    "summary_markdown", "plot_heatmaps", "write_grid_csv", "read_grid_csv", "write_robustness",
    "parse_scales",
]

#: The columns of the long CSV: one row per checkpoint member, grid point and episode.
CSV_COLUMNS = ("env", "algorithm", "seed", "checkpoint_frames", "friction_scale", "mass_scale", "episode", "return")
_GROUP = ("env", "checkpoint_frames")  # a summary compares the arms of one env at one budget


def _clean(value: float) -> float:
    """``value`` to 6 significant digits: the scale applied is then the one the CSV shows."""
    return float(f"{float(value):.6g}")


def parse_scales(text: str, name: str = "scales") -> tuple[float, ...]:
    """Scales from the command line: ``LOW:HIGH:N`` (``N`` evenly spaced values, ends included)
    or a comma-separated list (``0.5,1,2``). Raises a one-line ``ValueError`` naming ``name``."""
    text = str(text).strip()
    try:
        if ":" in text:
            low, high, count = text.split(":")
            values = linspace(float(low), float(high), int(count))
        else:
            values = tuple(_clean(float(v)) for v in text.split(",") if v.strip())
    except ValueError:
        raise ValueError(f"{name}={text!r}: give LOW:HIGH:N (e.g. 0.1:3.0:10) or a list (e.g. 0.5,1,2)") from None
    if not values:
        raise ValueError(f"{name}={text!r}: no scale given")
    return values


def linspace(low: float, high: float, count: int) -> tuple[float, ...]:
    """``count`` evenly spaced scales from ``low`` to ``high``, both included."""
    if count < 1:
        raise ValueError(f"count={count}: must be at least 1")
    return tuple(_clean(v) for v in np.linspace(low, high, count))


@dataclass(frozen=True)
class Grid:
    """The dynamics a checkpoint is evaluated under: every friction scale with every mass scale.

    Args:
        friction_scales (sequence of float): multipliers of every geom's friction. Defaults to ``(1.0,)``.
        mass_scales (sequence of float): multipliers of ``body``'s mass. Defaults to ``(1.0,)``.
        body (str): the MuJoCo body whose mass is scaled. Defaults to ``"torso"``.
    """

    friction_scales: tuple[float, ...] = (1.0,)
    mass_scales: tuple[float, ...] = (1.0,)
    body: str = "torso"

    def __post_init__(self):
        from torchrl_csac.dynamics import check_scale

        for name, scales in (("friction_scale", self.friction_scales), ("mass_scale", self.mass_scales)):
            if len(scales) == 0:
                raise ValueError(f"{name}: the grid needs at least one scale")
            object.__setattr__(self, name + "s", tuple(_clean(check_scale(name, s)) for s in scales))

    def points(self) -> list[tuple[float, float]]:
        """``(friction_scale, mass_scale)`` pairs, friction-major; point ``p`` gets seed ``seed + p``."""
        return [(f, m) for f in self.friction_scales for m in self.mass_scales]

    def __len__(self) -> int:
        return len(self.friction_scales) * len(self.mass_scales)


@dataclass(frozen=True)
class Preset:
    """A named grid for one task (``task`` is the gymnasium task without its version)."""

    task: str
    grid: Grid
    description: str


#: Grids over the bounds of RRLS's uncertainty sets (from M2TD3), each dimension 10 evenly spaced
#: points, applied as multipliers of the nominal model (docs/robustness.md compares the two).
PRESETS: dict[str, Preset] = {
    "rrls-halfcheetah-1d": Preset("HalfCheetah", Grid(linspace(0.1, 3.0, 10)),
                                  "HalfCheetah: friction x [0.1, 3.0]"),
    "rrls-halfcheetah-2d": Preset("HalfCheetah", Grid(linspace(0.1, 4.0, 10), linspace(0.1, 7.0, 10)),
                                  "HalfCheetah: friction x [0.1, 4.0] by torso mass x [0.1, 7.0]"),
    "rrls-hopper-1d": Preset("Hopper", Grid(linspace(0.1, 3.0, 10)), "Hopper: friction x [0.1, 3.0]"),
    "rrls-hopper-2d": Preset("Hopper", Grid(linspace(0.1, 3.0, 10), linspace(0.1, 3.0, 10)),
                             "Hopper: friction x [0.1, 3.0] by torso mass x [0.1, 3.0]"),
}


# --------------------------------------------------------------------------------------------- evaluation
def evaluate_grid(
    path: str | Path,
    grid: Grid,
    *,
    episodes: int = 1,
    seed: int = 0,
    action: str = "mean",
    task: str | None = None,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Evaluate every member of the run saved at ``path`` at every point of ``grid``.

    Args:
        path: a checkpoint, or a ``checkpoints/`` folder (its newest intact checkpoint).
        grid: the friction and mass scales, and the body whose mass is scaled.

    Keyword Args:
        episodes (int): episodes per member and grid point. Defaults to ``1``.
        seed (int): the seed of point 0; point ``p`` is seeded with ``seed + p``. Defaults to ``0``.
        action (str): the deterministic action, ``"mean"`` or ``"mode"``
            (:func:`~csac_recipe.models.evaluation_policy`). Defaults to ``"mean"``.
        task (str, optional): refuse a checkpoint of another task (a preset's). Defaults to no check.
        log (callable, optional): called with a line after each grid point. Defaults to silence.

    Returns one row per member, point and episode, with the keys of :data:`CSV_COLUMNS`: the
    member's training ``seed``, and ``return`` of that one episode. A run trained under a
    friction shift (``env.shift``) is evaluated on its nominal model: the grid sets the dynamics.
    """
    from csac_recipe.checkpoint import load_run
    from csac_recipe.envs import env_id, make_env
    from csac_recipe.evaluation import ACTIONS, checkpoint_frames
    from csac_recipe.models import evaluation_policy
    from csac_recipe.population import evaluate_members
    from torchrl_csac.dynamics import ModelScaler, mujoco_models

    if action not in ACTIONS:
        raise StartupError(f"action={action!r}: allowed are {', '.join(ACTIONS)}")
    if int(episodes) < 1:
        raise StartupError(f"episodes={episodes}: must be at least 1")
    loss, cfg = load_run(path)
    env_cfg = dict(cfg["env"], shift=None)  # the grid, not a training schedule, sets the dynamics
    name = env_id(env_cfg)
    if task is not None and env_cfg["task"] != task:
        raise StartupError(f"the grid is for {task}; the run at {path} is {name}")
    try:
        policy = evaluation_policy(loss.actor_network, action)
    except ValueError as err:
        raise StartupError(f"action={action}: {err}") from None
    members, frames = int(cfg["population"]), checkpoint_frames(path)
    max_steps = int(env_cfg["max_episode_steps"])
    algorithm, first_seed = str(cfg["loss"]["name"]), int(cfg["seed"])
    env = make_env(env_cfg, num_envs=members)
    rows = []
    try:
        try:
            scaler = ModelScaler(mujoco_models(env), body=grid.body)
        except TypeError:
            raise StartupError(f"{name}: the grid scales a MuJoCo model's friction and masses; "
                               f"the run at {path} has no MuJoCo env") from None
        except ValueError as err:
            raise StartupError(f"{name}: {err}") from None
        for point, (friction_scale, mass_scale) in enumerate(grid.points()):
            start = time.perf_counter()
            scaler.set(friction_scale, mass_scale)
            env.set_seed(int(seed) + point)
            for episode in range(int(episodes)):
                results = evaluate_members(env, policy, members=members, episodes=1, max_steps=max_steps)
                for member, result in enumerate(results):
                    rows.append({
                        "env": name, "algorithm": algorithm, "seed": first_seed + member,
                        "checkpoint_frames": frames, "friction_scale": friction_scale, "mass_scale": mass_scale,
                        "episode": episode, "return": float(result["return"]),
                    })
            if log is not None:
                returns = [r["return"] for r in rows[-members * int(episodes):]]
                who = f"seed {first_seed}" if members == 1 else f"seeds {first_seed}-{first_seed + members - 1}"
                log(f"{name} {algorithm} {who} {frames} frames: "
                    f"point {point + 1}/{len(grid)} friction x{friction_scale:g} {grid.body} mass x{mass_scale:g}: "
                    f"mean return {np.mean(returns):.1f} ({time.perf_counter() - start:.1f} s)")
        scaler.set(1.0, 1.0)
    finally:
        if not env.is_closed:
            env.close()
    return rows


# --------------------------------------------------------------------------------------------- CSV
def write_grid_csv(rows: Iterable[Mapping[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` as the long CSV (:data:`CSV_COLUMNS`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(row[k]) if isinstance(row[k], float) else row[k]) for k in CSV_COLUMNS})
    return path


def read_grid_csv(paths: str | Path | Sequence[str | Path]) -> list[dict[str, Any]]:
    """The rows of one or more long CSVs written by :func:`write_grid_csv`, typed."""
    paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
    rows = []
    for path in paths:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: not a robustness CSV (no column {', '.join(missing)})")
            for row in reader:
                rows.append({
                    "env": row["env"], "algorithm": row["algorithm"], "seed": int(row["seed"]),
                    "checkpoint_frames": int(row["checkpoint_frames"]),
                    "friction_scale": float(row["friction_scale"]), "mass_scale": float(row["mass_scale"]),
                    "episode": int(row["episode"]), "return": float(row["return"]),
                })
    return rows


# --------------------------------------------------------------------------------------------- summary
def _point_means(rows: Iterable[Mapping[str, Any]]) -> dict[tuple, dict[tuple[float, float], float]]:
    """Per member ``(env, checkpoint_frames, algorithm, seed)``: its mean return at each grid point."""
    returns: dict[tuple, dict[tuple[float, float], list[float]]] = defaultdict(lambda: defaultdict(list))
    seen = set()
    for row in rows:
        member = (row["env"], row["checkpoint_frames"], row["algorithm"], row["seed"])
        episode = (*member, row["friction_scale"], row["mass_scale"], row["episode"])
        if episode in seen:  # the same checkpoint given twice would weigh its member double
            raise ValueError(f"{row['env']} at {row['checkpoint_frames']} frames: {row['algorithm']} "
                             f"seed {row['seed']} has episode {row['episode']} at friction "
                             f"x{row['friction_scale']:g}, mass x{row['mass_scale']:g} twice; "
                             "give each checkpoint once")
        seen.add(episode)
        returns[member][(row["friction_scale"], row["mass_scale"])].append(float(row["return"]))
    return {member: {point: float(np.mean(v)) for point, v in points.items()} for member, points in returns.items()}


def member_scores(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per member: the average over the grid points of its mean return at each point, and the
    worst case (the lowest of those means), with the point where it falls.

    Every member of one env and checkpoint budget must have been evaluated on the same points
    (the arms are compared on one grid), else a one-line ``ValueError``.
    """
    means = _point_means(rows)
    grids: dict[tuple, set] = {}
    for (env, frames, algorithm, seed), points in means.items():
        grid = grids.setdefault((env, frames), set(points))
        if set(points) != grid:
            raise ValueError(f"{env} at {frames} frames: {algorithm} seed {seed} was evaluated on {len(points)} "
                             f"grid points, another member on {len(grid)} other ones; compare one grid at a time")
    out = []
    for (env, frames, algorithm, seed), points in sorted(means.items()):
        worst = min(points, key=points.get)
        out.append({
            "env": env, "checkpoint_frames": frames, "algorithm": algorithm, "seed": seed, "points": len(points),
            "average_return": float(np.mean(list(points.values()))), "worst_return": points[worst],
            "worst_friction_scale": worst[0], "worst_mass_scale": worst[1],
        })
    return out


def arm_summary(
    members: Sequence[Mapping[str, Any]], *, baseline: str | None = "sac", reps: int = 50_000, seed: int = 0
) -> list[dict[str, Any]]:
    """Per arm (env, checkpoint budget, algorithm): the IQM over its members of the average and
    of the worst-case return, each with its 95 % stratified-bootstrap CI, and P(arm > ``baseline``)
    of each with its CI (:mod:`csac_recipe.results`'s statistics; NaN when the env and
    budget have no ``baseline`` arm, or for the baseline itself).

    Keyword Args:
        baseline (str, optional): the algorithm compared against. Defaults to ``"sac"``.
        reps (int): bootstrap replications. Defaults to ``50_000``.
        seed (int): seed of the bootstrap. Defaults to ``0``.
    """
    from csac_recipe.results import iqm_with_ci, probability_of_improvement

    arms: dict[tuple, list[Mapping[str, Any]]] = defaultdict(list)
    for row in members:
        arms[(row["env"], row["checkpoint_frames"], row["algorithm"])].append(row)
    out = []
    for (env, frames, algorithm), group in sorted(arms.items()):
        base = arms.get((env, frames, baseline)) if baseline is not None and algorithm != baseline else None
        summary = {"env": env, "checkpoint_frames": frames, "algorithm": algorithm, "members": len(group)}
        for stat in ("average", "worst"):
            scores = np.array([m[f"{stat}_return"] for m in group])
            iqm, lo, hi = iqm_with_ci(scores, reps=reps, seed=seed)
            summary.update({f"{stat}_iqm": iqm, f"{stat}_iqm_low": lo, f"{stat}_iqm_high": hi})
            if base:
                p, p_lo, p_hi = probability_of_improvement(
                    scores, np.array([m[f"{stat}_return"] for m in base]), reps=reps, seed=seed)
            else:
                p = p_lo = p_hi = math.nan
            summary.update({f"{stat}_p": p, f"{stat}_p_low": p_lo, f"{stat}_p_high": p_hi})
        out.append(summary)
    return out


def _ci(value: float, low: float, high: float, digits: int = 0) -> str:
    if math.isnan(value):
        return "–"
    text = f"{value:.{digits}f}"
    return text if math.isnan(low) else f"{text} [{low:.{digits}f}, {high:.{digits}f}]"


def summary_markdown(
    members: Sequence[Mapping[str, Any]], arms: Sequence[Mapping[str, Any]], *, baseline: str | None = "sac",
    body: str | None = None,
) -> str:
    """The summary page: per env and budget, a table of the arms (IQM [95 % CI] of the average
    and worst-case return, P(arm > ``baseline``) [95 % CI] of each), then one of the members."""
    mass = f"{body} mass" if body else "mass"
    lines = ["# Returns over a grid of dynamics", ""]
    grid_size = {(m["env"], m["checkpoint_frames"]): m["points"] for m in members}
    vs = f"P(> {baseline})" if baseline else "P"
    for env, frames in sorted(grid_size):
        lines += [f"## {env}, {frames} frames ({grid_size[env, frames]} grid points)", "",
                  "Average: the mean over the grid of a member's mean return at each point; worst case: the lowest "
                  "of those means. IQM over the members, 95 % stratified-bootstrap CIs.", "",
                  f"| algorithm | members | IQM average | IQM worst case | {vs} average | {vs} worst case |",
                  "|---|---:|---:|---:|---:|---:|"]
        for arm in arms:
            if (arm["env"], arm["checkpoint_frames"]) != (env, frames):
                continue
            lines.append(
                f"| {arm['algorithm']} | {arm['members']} | "
                f"{_ci(arm['average_iqm'], arm['average_iqm_low'], arm['average_iqm_high'])} | "
                f"{_ci(arm['worst_iqm'], arm['worst_iqm_low'], arm['worst_iqm_high'])} | "
                f"{_ci(arm['average_p'], arm['average_p_low'], arm['average_p_high'], 2)} | "
                f"{_ci(arm['worst_p'], arm['worst_p_low'], arm['worst_p_high'], 2)} |")
        lines += ["", f"| algorithm | seed | average | worst case | at friction x | at {mass} x |",
                  "|---|---:|---:|---:|---:|---:|"]
        for m in members:
            if (m["env"], m["checkpoint_frames"]) == (env, frames):
                lines.append(f"| {m['algorithm']} | {m['seed']} | {m['average_return']:.1f} | {m['worst_return']:.1f} "
                             f"| {m['worst_friction_scale']:g} | {m['worst_mass_scale']:g} |")
        lines.append("")
    return "\n".join(lines)


def plot_heatmaps(rows: Sequence[Mapping[str, Any]], out_dir: str | Path, *, body: str | None = None) -> list[Path]:
    """One PNG per arm (env, checkpoint budget, algorithm): the mean return over its members and
    episodes at each grid point, friction scale across, mass scale up; the arms of one env and
    budget share one colour scale. A grid with one mass scale is a single row."""
    import matplotlib

    from csac_recipe.results import _slug  # the file names the results tool gives its figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells: dict[tuple, dict[tuple[float, float], list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        cells[(row["env"], row["checkpoint_frames"], row["algorithm"])][
            (row["friction_scale"], row["mass_scale"])].append(float(row["return"]))
    limits: dict[tuple, list[float]] = {}
    for (env, frames, _), points in cells.items():
        values = [np.mean(v) for v in points.values()]
        low, high = limits.get((env, frames), (math.inf, -math.inf))
        limits[(env, frames)] = [min(low, min(values)), max(high, max(values))]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for (env, frames, algorithm), points in sorted(cells.items()):
        frictions = sorted({f for f, _ in points})
        masses = sorted({m for _, m in points})
        image = np.full((len(masses), len(frictions)), np.nan)
        for (f, m), values in points.items():
            image[masses.index(m), frictions.index(f)] = np.mean(values)
        low, high = limits[(env, frames)]
        fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(frictions), 1.6 + 0.5 * len(masses)), dpi=120)
        mesh = ax.imshow(image, origin="lower", aspect="auto", cmap="viridis", vmin=low, vmax=high)
        for i in range(len(masses)):
            for j in range(len(frictions)):
                if not np.isnan(image[i, j]):
                    ax.text(j, i, f"{image[i, j]:.0f}", ha="center", va="center", fontsize=6,
                            color="white" if image[i, j] < (low + high) / 2 else "black")
        ax.set_xticks(range(len(frictions)), [f"{f:.3g}" for f in frictions], fontsize=7)
        ax.set_yticks(range(len(masses)), [f"{m:.3g}" for m in masses], fontsize=7)
        ax.set_xlabel("friction scale")
        ax.set_ylabel(f"{body} mass scale" if body else "mass scale")
        members = len({row["seed"] for row in rows
                       if (row["env"], row["checkpoint_frames"], row["algorithm"]) == (env, frames, algorithm)})
        ax.set_title(f"{env} {algorithm}, {frames} frames: mean return (n={members})", fontsize=9)
        fig.colorbar(mesh, ax=ax, label="return")
        fig.tight_layout()
        path = out_dir / f"heatmap_{_slug(env)}_{_slug(algorithm)}_{frames}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def write_robustness(
    rows: Sequence[Mapping[str, Any]], out_dir: str | Path, *, baseline: str | None = "sac", reps: int = 50_000,
    body: str | None = None,
) -> dict[str, Any]:
    """Write the summary of ``rows`` into ``out_dir``: ``members.csv`` (per member: average and
    worst-case return over the grid), ``summary.csv`` (per arm: the IQMs and probabilities with
    their CIs), ``summary.md`` (both as tables) and the heatmaps (:func:`plot_heatmaps`).
    Returns the paths written and the two tables."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    members = member_scores(rows)
    arms = arm_summary(members, baseline=baseline, reps=reps)
    paths = {"members": _write_table(members, out_dir / "members.csv"),
             "summary_csv": _write_table(arms, out_dir / "summary.csv")}
    paths["summary"] = out_dir / "summary.md"
    paths["summary"].write_text(summary_markdown(members, arms, baseline=baseline, body=body))
    paths["heatmaps"] = plot_heatmaps(rows, out_dir, body=body)
    return {"paths": paths, "members": members, "arms": arms}


def _write_table(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(rows)
    return path
