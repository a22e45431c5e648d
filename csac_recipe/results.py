"""Results tool: learning curves, final-return table (mean ± std, IQM [95 % CI]) and a raw-curve CSV.

Reads the runs written by ``recipes/train.py``. A run folder is any folder holding
``.hydra/config.yaml``; its scalars are read from the TensorBoard event files under it
(``<run>/<logger.subdir>/<logger.exp_name>/events.out.tfevents.*``) or, for ``logger=csv`` runs, from
TorchRL's CSV logger files (``<run>/<logger.subdir>/<exp_name>/scalars/<tag>.csv``). Folders are
searched recursively, so a Hydra multirun sweep folder (numbered job folders) works as well.

Each run is labelled from its saved config: env = ``env.task-env.version`` (plus any ``env_by``
fields), algorithm = ``loss.name`` (plus ``field=value`` for each ``group_by`` field, for ablations),
seed = ``seed``. The x axis is env frames: the recipe logs every scalar with ``step=frames``.

    runs = discover_runs(["outputs", "multirun"], group_by=["loss.beta"])
    write_results(runs, "my_results", last_k=5)

or, from the CSV that ``write_results`` wrote, ``write_results(read_curves_csv(path), out)``.
The command line is ``recipes/results.py``; docs/results.md explains every output.
"""
from __future__ import annotations

import csv
import math
import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from csac_recipe.config import PRIOR_KEYS

__all__ = [
    "EVAL_TAG", "KL_TAG", "BETA_TAG", "Run", "GroupSummary",
    "discover_runs", "load_run", "read_scalars", "dedupe_runs", "truncate_runs", "protocol_line", "write_runs_csv",
    "final_returns", "summarize", "iqm_with_ci", "mean_curve", "probability_of_improvement", "frames_to_reach",
    "comparison_table", "read_reference_csv",
    "markdown_table", "plot_curves", "write_curves_csv", "read_curves_csv", "write_results",
]

EVAL_TAG = "eval/return"   # mean return of the deterministic evaluation episodes (recipe: eval/<k>)
KL_TAG = "train/kl"        # CSACLoss's KL(pi || prior), mean over the logged updates
BETA_TAG = "train/beta"    # CSACLoss's KL weight (changes when loss.target_kl is set)
CSV_COLUMNS = ("env", "algorithm", "seed", "run_dir", "tag", "step", "value")
RUN_COLUMNS = ("env", "algorithm", "seed", "run_dir")
# Config fields saved per run in runs.csv and summarised in the table's protocol line: the
# protocol, then the KL weight and the prior's schedule of both CSAC losses.
META_FIELDS = (
    "total_frames", "eval.every_frames", "eval.episodes", "env.max_episode_steps",
    "collector.init_random_frames", "collector.utd_ratio", "replay_buffer.batch_size",
    *(f"loss.{key}" for key in PRIOR_KEYS),
)


@dataclass
class Run:
    env: str
    algorithm: str
    seed: int
    run_dir: str
    curves: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # tag -> (steps, values)
    meta: dict[str, str] = field(default_factory=dict)  # protocol fields of the config (META_FIELDS)

    @property
    def key(self) -> tuple[str, str, int]:
        return self.env, self.algorithm, self.seed


# --------------------------------------------------------------------------------------------- reading
def _select(cfg, key: str):
    from omegaconf import OmegaConf

    return OmegaConf.select(cfg, key, default=None, throw_on_resolution_failure=False)


def _fmt_value(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _labels(cfg, group_by: Sequence[str], env_by: Sequence[str]) -> tuple[str, str, int]:
    task, version = _select(cfg, "env.task"), _select(cfg, "env.version")
    env = f"{task}-{version}" if version is not None else str(task)
    env_extra = [f"{k.split('.')[-1]}={_fmt_value(_select(cfg, k))}" for k in env_by if _select(cfg, k) is not None]
    if env_extra:
        env = f"{env} ({', '.join(env_extra)})"
    algorithm = str(_select(cfg, "loss.name"))
    extra = [f"{k.split('.')[-1]}={_fmt_value(_select(cfg, k))}" for k in group_by if _select(cfg, k) is not None]
    if extra:
        algorithm = f"{algorithm} ({', '.join(extra)})"
    seed = _select(cfg, "seed")
    return env, algorithm, int(seed) if seed is not None else 0


def _dedupe_steps(steps: Iterable[float], values: Iterable[float]) -> tuple[np.ndarray, np.ndarray]:
    """Sorted by step; a step logged twice (a resumed run re-logging) keeps its last value."""
    by_step: dict[float, float] = {}
    for s, v in zip(steps, values):
        by_step[float(s)] = float(v)
    order = sorted(by_step)
    return np.asarray(order, dtype=float), np.asarray([by_step[s] for s in order], dtype=float)


def read_scalars(run_dir: str | Path, tags: Sequence[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The ``tags`` scalars of one run folder: TensorBoard event files first, else TorchRL CSV files.

    Every event file below ``run_dir`` (except inside nested run folders) is read; several files
    in one folder (a resumed run appends a new one) are read in write order, as TensorBoard reads
    them: a resumed run's purge marker (``SummaryWriter(purge_step=T)``) drops the steps >= T that
    the earlier files logged after the checkpoint it resumed from.
    """
    run_dir = Path(run_dir)
    raw: dict[str, tuple[list, list]] = {t: ([], []) for t in tags}
    event_dirs = sorted({p.parent for p in run_dir.rglob("events.out.tfevents.*") if _owner(p, run_dir)})
    if event_dirs:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        for d in event_dirs:
            for t, steps, values in _read_event_dir(d, tags, EventAccumulator):
                raw[t][0].extend(steps)
                raw[t][1].extend(values)
    else:
        for t in tags:
            for f in sorted(run_dir.rglob(f"scalars/{t}.csv")):
                if not _owner(f, run_dir):
                    continue
                with open(f, newline="") as fh:
                    for row in csv.reader(fh):
                        if len(row) == 2:
                            raw[t][0].append(float(row[0]))
                            raw[t][1].append(float(row[1]))
    return {t: _dedupe_steps(*raw[t]) for t in tags if raw[t][0]}


def _read_event_dir(folder: Path, tags: Sequence[str], accumulator_cls):
    """``(tag, steps, values)`` of one folder's event files, read one file after the other in
    write order. A file that starts with a purge marker at step T (TensorBoard's session START)
    first drops what the earlier files logged at steps >= T; a later file wins on shared steps."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.compat.proto.event_pb2 import SessionLog

    kept: dict[str, dict[float, float]] = {t: {} for t in tags}
    for f in sorted(folder.glob("events.out.tfevents.*"), key=_written_at):
        for event in EventFileLoader(str(f)).Load():
            if event.HasField("session_log") and event.session_log.status == SessionLog.START:
                for by_step in kept.values():
                    for step in [s for s in by_step if s >= event.step]:
                        del by_step[step]
        acc = accumulator_cls(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        have = set(acc.Tags().get("scalars", []))
        for t in tags:
            if t in have:
                kept[t].update({float(ev.step): ev.value for ev in acc.Scalars(t)})
    for t, by_step in kept.items():
        if by_step:
            yield t, list(by_step), list(by_step.values())


def _written_at(path: Path):
    """Order of event files: the creation time in their name (events.out.tfevents.<time>.<host>...),
    which survives copying, then the modification time."""
    try:
        created = float(path.name.split(".")[3])
    except (IndexError, ValueError):
        created = math.inf
    return created, path.stat().st_mtime, path.name


def _owner(path: Path, run_dir: Path) -> bool:
    """True when the nearest run folder (``.hydra/config.yaml``) above ``path`` is ``run_dir``."""
    for parent in path.parents:
        if parent == run_dir:
            return True
        if (parent / ".hydra" / "config.yaml").is_file():
            return False
    return False


def load_run(
    run_dir: str | Path,
    *,
    group_by: Sequence[str] = (),
    env_by: Sequence[str] = (),
    tags: Sequence[str] = (EVAL_TAG, KL_TAG, BETA_TAG),
) -> Run:
    """One run folder: its labels from ``.hydra/config.yaml`` and its ``tags`` curves."""
    from omegaconf import OmegaConf

    run_dir = Path(run_dir)
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    env, algorithm, seed = _labels(cfg, group_by, env_by)
    meta = {k: _fmt_value(v) for k in META_FIELDS if (v := _select(cfg, k)) is not None}
    return Run(env, algorithm, seed, _display_path(run_dir), read_scalars(run_dir, tags), meta)


def _display_path(path: Path) -> str:
    path = path.resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def discover_runs(
    paths: Sequence[str | Path],
    *,
    metric: str = EVAL_TAG,
    group_by: Sequence[str] = (),
    env_by: Sequence[str] = (),
    keep_duplicates: bool = False,
    extra_tags: Sequence[str] = (),
    log=print,
) -> list[Run]:
    """Every run folder under ``paths`` (recursively) that logged ``metric``, with its ``metric``,
    KL and β curves and those of ``extra_tags`` (absent from ``Run.curves`` where not logged).

    Folders with a config but no ``metric`` scalars (a resumed run's new Hydra folder: its events
    go to the original folder; a run stopped before its first evaluation) are skipped with a note.
    Runs sharing env, algorithm and seed are reduced to one (see ``dedupe_runs``) unless
    ``keep_duplicates``.
    """
    tags = list(dict.fromkeys([metric, KL_TAG, BETA_TAG, *extra_tags]))
    dirs: set[Path] = set()
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise FileNotFoundError(f"no such run or sweep folder: {p}")
        if (p / ".hydra" / "config.yaml").is_file():
            dirs.add(p.resolve())
        for cfg_file in p.rglob(".hydra/config.yaml"):
            dirs.add(cfg_file.parent.parent.resolve())
    runs = []
    for d in sorted(dirs):
        # One broken run (a malformed config, an unreadable log) is skipped in one line: the others
        # are still reported.
        try:
            if _is_population_folder(d):  # its members (members/seed<N>/) are the runs
                continue
            run = load_run(d, group_by=group_by, env_by=env_by, tags=tags)
        except Exception as err:
            log(f"skipped {_display_path(d)}: {_reading_error(err)}")
            continue
        if metric not in run.curves:
            log(f"skipped {run.run_dir}: no '{metric}' scalars")
            continue
        runs.append(run)
    if not keep_duplicates:
        runs = dedupe_runs(runs, metric=metric, log=log)
    return runs


def _reading_error(err: BaseException) -> str:
    """One line saying why a run folder could not be read."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    filename = getattr(err, "filename", None)
    where = f" ({filename})" if filename and not any(str(filename) in line for line in lines) else ""
    text = " ".join(lines) or "unreadable"
    return f"{type(err).__name__}: {text[:300]}{where}"


def _is_population_folder(run_dir: Path) -> bool:
    from omegaconf import OmegaConf

    population = _select(OmegaConf.load(run_dir / ".hydra" / "config.yaml"), "population")
    return isinstance(population, int) and population > 1


def dedupe_runs(runs: Sequence[Run], *, metric: str = EVAL_TAG, log=print) -> list[Run]:
    """One run per (env, algorithm, seed): the one that reached the most env frames (then the most
    evaluations, then the last folder name, i.e. the latest Hydra timestamp). The same folder read
    twice (from a CSV and from its events) is one run, kept without a note."""
    best: dict[tuple, Run] = {}
    for run in runs:
        other = best.get(run.key)
        same_folder = other is not None and other.run_dir == run.run_dir
        if other is None or _rank(run, metric) > _rank(other, metric):
            if other is not None and not same_folder:
                log(f"duplicate {run.key}: using {run.run_dir}, ignoring {other.run_dir}")
            best[run.key] = run
        elif not same_folder:
            log(f"duplicate {run.key}: using {other.run_dir}, ignoring {run.run_dir}")
    return sorted(best.values(), key=lambda r: r.key)


def truncate_runs(runs: Sequence[Run], max_frames: int) -> list[Run]:
    """The runs with every curve cut at ``max_frames`` env frames (points after it dropped), so that
    a longer run's first part compares with shorter runs of the same protocol."""
    cut = []
    for run in runs:
        curves = {tag: (steps[steps <= max_frames], values[steps <= max_frames])
                  for tag, (steps, values) in run.curves.items()}
        cut.append(Run(run.env, run.algorithm, run.seed, run.run_dir, curves, dict(run.meta)))
    return cut


def _rank(run: Run, metric: str):
    steps = run.curves[metric][0]
    return (steps[-1] if len(steps) else -1, len(steps), run.run_dir)


# --------------------------------------------------------------------------------------------- statistics
def final_returns(runs: Sequence[Run], *, metric: str = EVAL_TAG, last_k: int = 5) -> np.ndarray:
    """Per run, the mean of its last ``last_k`` logged ``metric`` values (fewer if it has fewer)."""
    return np.asarray([float(np.mean(r.curves[metric][1][-last_k:])) for r in runs])


# The bootstrap statistics below return exactly what rliable's metrics.aggregate_iqm and
# metrics.probability_of_improvement return on one task (tests/test_results.py pins the equality),
# without their per-call scipy overhead: the bootstrap calls them 50,000 times per estimate, and
# rliable's versions made regenerating a result set take minutes (benchmarks/bench_results_stats.py).
def interquartile_mean(scores: np.ndarray) -> float:
    """The 25 % trimmed mean of all ``scores``, computed as ``scipy.stats.trim_mean(scores, 0.25,
    axis=None)`` computes it (a partition, then the mean of the middle), so the value is the same
    to the bit."""
    flat = np.asarray(scores, dtype=float).ravel()
    cut = int(0.25 * flat.size)
    middle = np.partition(flat, (cut, flat.size - cut - 1))[cut:flat.size - cut]
    return float(np.mean(middle))


def improvement_probability(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) over all pairs of one task's scores ``x`` (n × 1) and ``y`` (m × 1), ties counting
    half: the Mann-Whitney U of ``x`` over ``y`` divided by n·m, 0.5 when the two are equal."""
    x = np.asarray(x, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    if np.array_equal(x, y):
        return 0.5
    wins = np.count_nonzero(x[:, None] > y[None, :])
    ties = np.count_nonzero(x[:, None] == y[None, :])
    return (wins + 0.5 * ties) / (x.size * y.size)


def iqm_with_ci(
    scores: np.ndarray, *, reps: int = 50_000, seed: int = 0, ci: float = 0.95
) -> tuple[float, float, float]:
    """Interquartile mean of ``scores`` (one per seed) and its stratified-bootstrap percentile CI,
    with rliable's ``get_interval_estimates`` and :func:`interquartile_mean` as the statistic:
    floor(n/4) scores cut at each end, so with < 4 seeds the IQM is the mean.
    """
    from rliable import library as rly

    scores = np.asarray(scores, dtype=float).reshape(-1, 1)  # (num_runs, num_tasks=1)
    if len(scores) < 2:
        value = float(scores[0, 0]) if len(scores) else math.nan
        return value, math.nan, math.nan
    # rliable 1.2.0's StratifiedBootstrap draws its indices from the global np.random (its
    # random_state argument only reaches arch, which does not draw them): seed and restore it.
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        point, interval = rly.get_interval_estimates(
            {"x": scores},
            lambda x: np.array([interquartile_mean(x)]),
            reps=reps,
            confidence_interval_size=ci,
        )
    finally:
        np.random.set_state(state)
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def probability_of_improvement(
    x: np.ndarray, y: np.ndarray, *, reps: int = 50_000, seed: int = 0, ci: float = 0.95
) -> tuple[float, float, float]:
    """P(X > Y) of two sets of per-seed scores (ties count half), with its stratified-bootstrap
    percentile CI: rliable's ``get_interval_estimates`` on the pair, with
    :func:`improvement_probability` as the statistic."""
    from rliable import library as rly

    x = np.asarray(x, dtype=float).reshape(-1, 1)
    y = np.asarray(y, dtype=float).reshape(-1, 1)
    point = float(improvement_probability(x, y))
    if len(x) < 2 or len(y) < 2:
        return point, math.nan, math.nan
    state = np.random.get_state()  # rliable draws from the global np.random (see iqm_with_ci)
    np.random.seed(seed)
    try:
        _, interval = rly.get_interval_estimates(
            {"pair": (x, y)},
            lambda a, b: np.array([improvement_probability(a, b)]),
            reps=reps,
            confidence_interval_size=ci,
        )
    finally:
        np.random.set_state(state)
    return point, float(interval["pair"][0, 0]), float(interval["pair"][1, 0])


def frames_to_reach(run: Run, threshold: float, *, metric: str = EVAL_TAG) -> float | None:
    """The first evaluation's env frames at which ``run``'s ``metric`` is at least ``threshold``
    (``None`` if it never is)."""
    steps, values = run.curves[metric]
    # Scalars are logged in float32: 9 successes in 10 episodes is float32(0.9) < 0.9, so the
    # threshold is compared at that precision.
    reached = np.flatnonzero(np.asarray(values) >= np.float32(threshold))
    return float(steps[reached[0]]) if len(reached) else None


def check_baselines(runs: Sequence[Run], baseline: str | Sequence[str] | None) -> list[str]:
    """The ``baseline`` names as a list, each an algorithm label of ``runs``; else a one-line
    ``ValueError`` listing the labels there are. Cheap, so a caller can check before any bootstrap."""
    baselines = [baseline] if isinstance(baseline, str) else list(baseline or [])
    algorithms = sorted({run.algorithm for run in runs})
    for name in baselines:
        if name not in algorithms:
            raise ValueError(f"baseline '{name}' is not an algorithm of these runs; they are: "
                             + ", ".join(f"'{a}'" for a in algorithms))
    return baselines


def comparison_table(
    runs: Sequence[Run], summaries: Sequence[GroupSummary], *, baseline: str | Sequence[str] | None = None,
    reach: Mapping[str, float] | None = None, metric: str = EVAL_TAG, reps: int = 50_000, seed: int = 0,
) -> str:
    """Per env and algorithm: the probability that its final return beats each ``baseline``'s (one
    column per baseline, with its 95 % CI), and the frames its seeds took to first reach
    ``reach[env]`` (median over the seeds that did, and how many did)."""
    baselines = check_baselines(runs, baseline)
    reach = dict(reach or {})
    groups = group_runs(runs)
    finals = {(s.env, s.algorithm): s.finals for s in summaries}
    head = ["env", "algorithm"] + [f"P(final > {name}) [95% CI]" for name in baselines]
    if reach:
        head.append("frames to reach (median, seeds that reached)")
    lines = ["| " + " | ".join(head) + " |", "|---|---|" + "---:|" * (len(head) - 2)]
    for (env, algorithm), group in groups.items():
        row = [env, algorithm]
        for name in baselines:
            base = finals.get((env, name))
            if algorithm == name or base is None:
                row.append("–")
            else:
                p, lo, hi = probability_of_improvement(finals[(env, algorithm)], base, reps=reps, seed=seed)
                row.append(f"{p:.2f} [{_num(lo, 2)}, {_num(hi, 2)}]")
        if reach:
            if env in reach:
                frames = [f for f in (frames_to_reach(r, reach[env], metric=metric) for r in group) if f is not None]
                median = f"{int(np.median(frames)):,}" if frames else "never"
                row.append(f"{median} ({len(frames)}/{len(group)} reached {reach[env]:g})")
            else:
                row.append("–")
        lines.append("| " + " | ".join(row) + " |")
    notes = []
    if baselines:
        header = " or ".join(baselines)
        whose = baselines[0] if len(baselines) == 1 else "the column's baseline"
        notes.append(f"P(final > {header}): the probability that a seed of the row's algorithm ends above a seed of "
                     f"{whose} (final {_metric_name(metric, plural=True)} as in the table above; ties count half), "
                     "rliable's "
                     "probability_of_improvement with a 95 % stratified-bootstrap CI; 0.5 is no difference.")
    if reach:
        notes.append(f"Frames to reach: the first evaluation at or above the {_metric_name(metric)} named, per seed.")
    return "\n".join(lines) + "\n\n" + " ".join(notes) + "\n"


def read_reference_csv(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """A reference curve CSV (columns ``env, step, mean, std, seeds, label``, as
    ``study/analysis/reference/make_reference.py`` writes it): env -> (steps, mean, std, label)."""
    rows: dict[str, list] = defaultdict(list)
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            rows[row["env"]].append((float(row["step"]), float(row["mean"]), float(row["std"]), row["label"]))
    out = {}
    for env, values in rows.items():
        values.sort()
        steps, mean, std, labels = zip(*values)
        out[env] = (np.asarray(steps), np.asarray(mean), np.asarray(std), labels[0])
    return out


@dataclass
class GroupSummary:
    env: str
    algorithm: str
    seeds: list[int]
    finals: np.ndarray
    mean: float
    std: float
    iqm: float
    ci_low: float
    ci_high: float
    frames: tuple[float, float]          # (min, max) last logged step across seeds
    kl: float | None = None               # mean over seeds of the run-mean of train/kl
    beta: float | None = None             # same for train/beta

    @property
    def n(self) -> int:
        return len(self.seeds)


def group_runs(runs: Sequence[Run]) -> dict[tuple[str, str], list[Run]]:
    groups: dict[tuple[str, str], list[Run]] = defaultdict(list)
    for run in sorted(runs, key=lambda r: r.key):
        groups[(run.env, run.algorithm)].append(run)
    return dict(sorted(groups.items()))


def _run_mean(runs: Sequence[Run], tag: str) -> float | None:
    values = [float(np.mean(r.curves[tag][1])) for r in runs if tag in r.curves and len(r.curves[tag][1])]
    return float(np.mean(values)) if values else None


def summarize(
    runs: Sequence[Run], *, metric: str = EVAL_TAG, last_k: int = 5, reps: int = 50_000, seed: int = 0
) -> list[GroupSummary]:
    """One ``GroupSummary`` per (env, algorithm), sorted."""
    out = []
    for (env, algorithm), group in group_runs(runs).items():
        finals = final_returns(group, metric=metric, last_k=last_k)
        iqm, lo, hi = iqm_with_ci(finals, reps=reps, seed=seed)
        last = [r.curves[metric][0][-1] for r in group]
        out.append(
            GroupSummary(
                env, algorithm, [r.seed for r in group], finals,
                mean=float(np.mean(finals)),
                std=float(np.std(finals, ddof=1)) if len(finals) > 1 else math.nan,
                iqm=iqm, ci_low=lo, ci_high=hi,
                frames=(float(min(last)), float(max(last))),
                kl=_run_mean(group, KL_TAG), beta=_run_mean(group, BETA_TAG),
            )
        )
    return out


def mean_curve(runs: Sequence[Run], *, metric: str = EVAL_TAG, ci: float = 0.95):
    """Seeds interpolated onto a common step grid; return (grid, mean, low, high).

    The grid is the union of the seeds' logged steps within the range every seed covers (no
    extrapolation); the band is the Student-t confidence interval of the mean across seeds
    (scipy.stats.t), none for a single seed.
    """
    from scipy import stats

    curves = [r.curves[metric] for r in runs]
    start = max(s[0] for s, _ in curves)
    stop = min(s[-1] for s, _ in curves)
    grid = np.unique(np.concatenate([s for s, _ in curves]))
    grid = grid[(grid >= start) & (grid <= stop)]
    ys = np.stack([np.interp(grid, s, v) for s, v in curves])
    mean = ys.mean(0)
    n = len(ys)
    if n < 2:
        return grid, mean, mean.copy(), mean.copy()
    half = stats.t.ppf(0.5 + ci / 2, n - 1) * ys.std(0, ddof=1) / math.sqrt(n)
    return grid, mean, mean - half, mean + half


# --------------------------------------------------------------------------------------------- outputs
def _metric_name(metric: str, *, plural: bool = False) -> str:
    """How the notes under a table name the summarised scalar: "return" for ``eval/return``."""
    if metric == EVAL_TAG:
        return "returns" if plural else "return"
    return f"{metric} values" if plural else metric


def _num(x: float | None, digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}"


def _frames(fr: tuple[float, float]) -> str:
    lo, hi = (int(round(v)) for v in fr)
    return f"{lo:,}" if lo == hi else f"{lo:,}–{hi:,}"


def markdown_table(summaries: Sequence[GroupSummary], *, last_k: int = 5, metric: str = EVAL_TAG) -> str:
    """The results table (GitHub markdown). KL / β columns only when some group logged them."""
    show_kl = any(s.kl is not None for s in summaries)
    show_beta = any(s.beta is not None for s in summaries)
    head = ["env", "algorithm", "seeds", "env frames", f"final {metric} (mean ± std)", "IQM [95% CI]"]
    if show_kl:
        head.append("mean KL")
    if show_beta:
        head.append("mean β")
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * 2 + ["---:"] * (len(head) - 2)) + "|"]
    # A rate (success rate, in [0, 1]) needs two decimals where a return gets one.
    digits = 2 if all(abs(x) <= 1 for s in summaries for x in s.finals) else 1
    for s in summaries:
        row = [
            s.env, s.algorithm, str(s.n), _frames(s.frames),
            f"{_num(s.mean, digits)} ± {_num(s.std, digits)}",
            f"{_num(s.iqm, digits)} [{_num(s.ci_low, digits)}, {_num(s.ci_high, digits)}]",
        ]
        if show_kl:
            row.append(_num(s.kl, 4))
        if show_beta:
            row.append(_num(s.beta, 4))
        lines.append("| " + " | ".join(row) + " |")
    note = (
        f"\nFinal {_metric_name(metric)}: mean of the last {last_k} evaluations of each "
        "seed. mean ± std across seeds "
        "(std with ddof=1); IQM = 25 % trimmed mean across seeds with a 95 % stratified-bootstrap "
        "percentile CI (rliable). env frames: last logged step (min–max across seeds)."
    )
    if show_kl:
        note += " mean KL / β: mean over each run's logged train/kl / train/beta, averaged across seeds."
    return "\n".join(lines) + "\n" + note + "\n"


@dataclass
class ShiftResponse:
    """How one run's return answered a change at ``at`` frames (a dynamics shift, a fork)."""

    run: Run
    before: float           # the return at the last evaluation before the change
    dip: float              # the lowest return after it, up to its recovery (or to the end)
    recovery: float | None  # frames from the change to the first evaluation back at the threshold


def shift_response(
    runs: Sequence[Run], at: float, *, evaluated_after: bool = True, metric: str = EVAL_TAG,
    recovered: float = 0.95,
) -> list[ShiftResponse]:
    """Per run with evaluations on both sides of the change at frame ``at``: its return just
    before, its dip, and the frames it took to get back to ``recovered`` x that return
    (``before - (1 - recovered) * |before|``, so that a negative return has a threshold below it,
    too). ``recovery`` is ``None`` for a run that never got back. The paper's claim this measures:
    CSAC recovers from a friction change in about 10k steps.

    ``evaluated_after``: whether an evaluation at frame ``at`` itself counts as after the change.
    It does for the recipe's dynamics shift (``env.shift.at_frames``: the evaluation env already
    runs the new dynamics there); it does not for a run forked or resumed at a checkpoint of
    frame ``at``, whose evaluation there is the source run's.
    """
    out = []
    for run in sorted(runs, key=lambda r: r.key):
        steps, values = run.curves.get(metric, (np.array([]), np.array([])))
        post = steps >= at if evaluated_after else steps > at
        pre = ~post
        if not pre.any() or not post.any():
            continue
        before = float(values[pre][-1])
        threshold = before - (1 - recovered) * abs(before)
        after_steps, after_values = steps[post], values[post]
        back = np.flatnonzero(after_values >= threshold)
        dip = float(after_values[: back[0] + 1 if len(back) else None].min())
        recovery = float(after_steps[back[0]] - at) if len(back) else None
        out.append(ShiftResponse(run, before, dip, recovery))
    return out


def shift_table(
    runs: Sequence[Run], at: float, *, evaluated_after: bool = True, metric: str = EVAL_TAG,
    recovered: float = 0.95,
) -> str:
    """Markdown of :func:`shift_response` (same arguments): per (env, algorithm), mean return
    before the change, mean dip (and its depth in % of the return before), and the recovery
    frames of each seed, with a caption naming the change frame and the threshold."""
    responses = shift_response(runs, at, evaluated_after=evaluated_after, metric=metric, recovered=recovered)
    lines = [
        "| env | algorithm | seeds | return before (mean) | dip (mean) | dip depth (mean) "
        "| frames to recover, per seed | recovered |",
        "|---|---|---:|---:|---:|---:|---|---:|",
    ]
    groups: dict[tuple[str, str], list[ShiftResponse]] = defaultdict(list)
    for r in responses:
        groups[(r.run.env, r.run.algorithm)].append(r)
    for (env, algorithm), group in sorted(groups.items()):
        depth = [100 * (g.before - g.dip) / abs(g.before) for g in group if g.before]
        per_seed = ", ".join(
            f"{g.run.seed}: " + ("never" if g.recovery is None else f"{int(g.recovery):,}") for g in group
        )
        lines.append(
            f"| {env} | {algorithm} | {len(group)} | {_num(float(np.mean([g.before for g in group])))} "
            f"| {_num(float(np.mean([g.dip for g in group])))} "
            f"| {_num(float(np.mean(depth)) if depth else None)} % | {per_seed} "
            f"| {sum(g.recovery is not None for g in group)}/{len(group)} |"
        )
    note = (
        f"\nChange at frame {int(at):,}. Return before: the last evaluation before it (one at frame "
        f"{int(at):,} counts as "
        f"{'after: the shift already applies there' if evaluated_after else 'before: the source run evaluated it'}). "
        "Dip: the lowest evaluation "
        f"after it up to the first one back at {recovered:.0%} of the return before or better (or to the "
        "end of the run); a negative depth means no evaluation fell below the return before. Frames to "
        "recover: from the change to that evaluation (a multiple of the evaluation interval)."
    )
    return "\n".join(lines) + "\n" + note + "\n"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.-]+", "_", text).strip("_")


def plot_curves(
    runs: Sequence[Run], out_dir: str | Path, *, metric: str = EVAL_TAG, prefix: str = "curves",
    ylabel: str | None = None, reference: Mapping[str, tuple] | None = None,
) -> list[Path]:
    """One PNG per env: per algorithm the mean across seeds and its 95 % CI band vs env frames;
    with ``reference`` (:func:`read_reference_csv`), that env's published curve as a dashed line
    with a ±1 std band, up to the frames the runs reach."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by_env: dict[str, dict[str, list[Run]]] = defaultdict(dict)
    for (env, algorithm), group in group_runs([r for r in runs if metric in r.curves]).items():
        by_env[env][algorithm] = group
    written = []
    for env, algos in sorted(by_env.items()):
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
        for algorithm, group in algos.items():
            grid, mean, lo, hi = mean_curve(group, metric=metric)
            (line,) = ax.plot(grid, mean, label=f"{algorithm} (n={len(group)})")
            if len(group) > 1:
                ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        if reference and env in reference:
            steps, ref_mean, ref_std, label = reference[env]
            last = max(r.curves[metric][0][-1] for group in algos.values() for r in group)
            keep = steps <= last * 1.05
            ax.plot(steps[keep], ref_mean[keep], "k--", label=f"{label} (mean ± std)")
            ax.fill_between(steps[keep], (ref_mean - ref_std)[keep], (ref_mean + ref_std)[keep], color="k",
                            alpha=0.08, linewidth=0)
        ax.set_title(f"{env}: mean and 95% CI across seeds")
        ax.set_xlabel("env frames")
        ax.set_ylabel(ylabel or metric)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        fig.tight_layout()
        path = out_dir / f"{prefix}_{_slug(env)}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def write_curves_csv(runs: Sequence[Run], path: str | Path) -> Path:
    """Every run's raw curves, one row per (run, tag, step): env, algorithm, seed, run_dir, tag, step, value."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for run in sorted(runs, key=lambda r: r.key):
            for tag, (steps, values) in sorted(run.curves.items()):
                for s, v in zip(steps, values):
                    step = int(s) if float(s).is_integer() else repr(float(s))
                    w.writerow([run.env, run.algorithm, run.seed, run.run_dir, tag, step, repr(float(v))])
    return path


def write_runs_csv(runs: Sequence[Run], path: str | Path) -> Path:
    """One row per run: env, algorithm, seed, run_dir and its config's ``META_FIELDS``."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(RUN_COLUMNS + META_FIELDS)
        for run in sorted(runs, key=lambda r: r.key):
            w.writerow([run.env, run.algorithm, run.seed, run.run_dir] + [run.meta.get(k, "") for k in META_FIELDS])
    return path


def read_curves_csv(path: str | Path) -> list[Run]:
    """The runs of a CSV written by ``write_curves_csv`` (or by anyone, with the same columns); their
    ``meta`` from the ``runs.csv`` beside it, when there is one."""
    raw: dict[tuple, dict[str, tuple[list, list]]] = defaultdict(lambda: defaultdict(lambda: ([], [])))
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = set(CSV_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: missing columns {sorted(missing)}")
        for row in reader:
            key = (row["env"], row["algorithm"], int(row["seed"]), row["run_dir"])
            steps, values = raw[key][row["tag"]]
            steps.append(float(row["step"]))
            values.append(float(row["value"]))
    meta: dict[tuple, dict[str, str]] = {}
    runs_csv = Path(path).with_name("runs.csv")
    if runs_csv.is_file():
        with open(runs_csv, newline="") as fh:
            for row in csv.DictReader(fh):
                key = (row["env"], row["algorithm"], int(row["seed"]), row["run_dir"])
                meta[key] = {k: row[k] for k in META_FIELDS if row.get(k)}
    return [
        Run(env, algo, seed, run_dir, {t: _dedupe_steps(*sv) for t, sv in tags.items()},
            dict(meta.get((env, algo, seed, run_dir), {})))
        for (env, algo, seed, run_dir), tags in sorted(raw.items())
    ]


def protocol_line(runs: Sequence[Run]) -> str:
    """What the runs' configs say about the protocol, e.g. "5 deterministic evaluation episodes
    every 10000 env frames; total_frames 100000; seeds 0-4". Mixed values are listed."""
    def values(key):
        return sorted({r.meta[key] for r in runs if key in r.meta}, key=_natural)

    parts = []
    episodes, every = values("eval.episodes"), values("eval.every_frames")
    if episodes and every:
        parts.append(f"{'/'.join(episodes)} deterministic evaluation episodes every {'/'.join(every)} env frames "
                     "and at the end")
    for key in ("total_frames", "env.max_episode_steps", "collector.init_random_frames", "collector.utd_ratio"):
        if values(key):
            parts.append(f"{key.split('.')[-1]} {'/'.join(values(key))}")
    seeds = sorted({r.seed for r in runs})
    contiguous = seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2
    parts.append("seeds " + (f"{seeds[0]}-{seeds[-1]}" if contiguous else ", ".join(map(str, seeds))))
    return "Protocol (from the runs' configs): " + "; ".join(parts) + "."


def _natural(text: str):
    try:
        return (0, float(text), text)
    except ValueError:
        return (1, 0.0, text)


def write_results(
    runs: Sequence[Run],
    out_dir: str | Path,
    *,
    metric: str = EVAL_TAG,
    last_k: int = 5,
    reps: int = 50_000,
    seed: int = 0,
    write_csv: bool = True,
    change_at: float | None = None,
    evaluated_after: bool = True,
    baseline: str | Sequence[str] | None = None,
    reach: Mapping[str, float] | None = None,
    reference: str | Path | None = None,
) -> dict[str, object]:
    """Write ``results.md`` (table), ``summary.csv`` (its numbers), ``curves.csv`` (raw curves) and
    ``runs.csv`` (each run's protocol fields), both unless ``write_csv`` is false,
    ``curves_<env>.png`` / ``kl_<env>.png``, and with ``change_at`` the dip-and-recovery table
    ``recovery.md`` (:func:`shift_table`, with ``evaluated_after``) into ``out_dir``. With
    ``baseline`` (one name or several) or ``reach``, ``results.md`` gains :func:`comparison_table`;
    with ``reference`` (a CSV for :func:`read_reference_csv`), the return plots show the published
    curve."""
    runs = [r for r in runs if metric in r.curves]
    if not runs:
        raise ValueError(f"no run has '{metric}' scalars")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summaries = summarize(runs, metric=metric, last_k=last_k, reps=reps, seed=seed)
    table = markdown_table(summaries, last_k=last_k, metric=metric)
    if baseline or reach:
        table += "\n" + comparison_table(runs, summaries, baseline=baseline, reach=reach, metric=metric, reps=reps,
                                         seed=seed)
    if any(r.meta for r in runs):
        table += "\n" + protocol_line(runs) + "\n"
    (out_dir / "results.md").write_text(table)
    if change_at is not None:
        recovery = shift_table(runs, change_at, evaluated_after=evaluated_after, metric=metric)
        (out_dir / "recovery.md").write_text(recovery)
        table += "\n" + recovery
    with open(out_dir / "summary.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["env", "algorithm", "seeds", "n", "frames_min", "frames_max", "finals", "mean", "std",
                    "iqm", "iqm_ci_low", "iqm_ci_high", "mean_kl", "mean_beta"])
        for s in summaries:
            w.writerow([s.env, s.algorithm, " ".join(map(str, s.seeds)), s.n, int(s.frames[0]), int(s.frames[1]),
                        " ".join(repr(float(x)) for x in s.finals), s.mean, s.std, s.iqm, s.ci_low, s.ci_high,
                        "" if s.kl is None else s.kl, "" if s.beta is None else s.beta])
    ylabel = "evaluation return" if metric == EVAL_TAG else metric
    published = read_reference_csv(reference) if reference else None
    pngs = plot_curves(runs, out_dir, metric=metric, prefix="curves", ylabel=ylabel, reference=published)
    if any(KL_TAG in r.curves for r in runs):
        pngs += plot_curves(runs, out_dir, metric=KL_TAG, prefix="kl", ylabel="KL(π ‖ prior) (train/kl)")
    csv_path = None
    if write_csv:
        csv_path = write_curves_csv(runs, out_dir / "curves.csv")
        write_runs_csv(runs, out_dir / "runs.csv")
    return {"table": table, "summaries": summaries, "pngs": pngs, "csv": csv_path}
