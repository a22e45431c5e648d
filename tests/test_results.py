"""The results tool on small synthetic run folders (Hydra config + TensorBoard events, the recipe's tags)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rliable")
pytest.importorskip("matplotlib")

from csac_recipe import results as R  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "recipes" / "results.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STEPS = [10_000, 20_000, 30_000, 40_000, 50_000, 60_000]

# What Hydra saves as .hydra/config.yaml: the composed config, interpolations unresolved.
CONFIG = """\
env:
  task: {task}
  version: v4
  max_episode_steps: 1000
  kwargs: {{}}
loss:
  name: {loss}
  beta: {beta}
  prior_update: {prior}
logger:
  backend: {backend}
  subdir: {subdir}
  exp_name: ${{loss.name}}_${{env.task}}-${{env.version}}_seed${{seed}}
  every_frames: 1000
eval:
  every_frames: 10000
  episodes: 5
seed: {seed}
total_frames: 60000
"""


def make_run(run_dir, *, task="HalfCheetah", loss="csac", seed=0, returns, steps=STEPS, kl=None,
             beta=0.01, prior="soft", backend="tensorboard", extra=None):
    """A folder as recipes/train.py leaves it: .hydra/config.yaml and the logger's files."""
    run_dir = Path(run_dir)
    (run_dir / ".hydra").mkdir(parents=True)
    subdir = "tb" if backend == "tensorboard" else "csv"
    (run_dir / ".hydra" / "config.yaml").write_text(
        CONFIG.format(task=task, loss=loss, seed=seed, beta=beta, prior=prior, backend=backend, subdir=subdir)
    )
    exp = run_dir / subdir / f"{loss}_{task}-v4_seed{seed}"
    scalars = {"eval/return": list(zip(steps, returns)), "eval/length": [(s, 1000.0) for s in steps]}
    if kl is not None:
        scalars["train/kl"] = [(s, kl) for s in steps]
        scalars["train/beta"] = [(s, beta) for s in steps]
    for tag, points in (extra or {}).items():
        scalars[tag] = points
    if backend == "tensorboard":
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(log_dir=str(exp))
        for tag, points in scalars.items():
            for s, v in points:
                writer.add_scalar(tag, v, global_step=s)
        writer.close()
    else:  # TorchRL's CSVLogger layout: scalars/<tag>.csv with "step,value" lines
        for tag, points in scalars.items():
            f = exp / "scalars" / f"{tag}.csv"
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text("".join(f"{s},{v}\n" for s, v in points))
    return run_dir


def flat(final, n=len(STEPS)):
    """A curve rising to ``final`` whose last 5 values are all ``final`` (integers: exact in float32)."""
    return [0.0] * (n - 5) + [float(final)] * 5


@pytest.fixture
def five_seeds(tmp_path):
    """HalfCheetah csac seeds with finals 1, 2, 3, 4, 100 and sac seeds with finals 10, 20, 30."""
    root = tmp_path / "outputs"
    for seed, final in enumerate([1, 2, 3, 4, 100]):
        make_run(root / "HalfCheetah-v4" / "csac" / f"seed{seed}_2026", seed=seed, returns=flat(final), kl=0.5)
    for seed, final in enumerate([10, 20, 30]):
        make_run(root / "HalfCheetah-v4" / "sac" / f"seed{seed}_2026", loss="sac", seed=seed, returns=flat(final))
    return root


def test_reads_config_labels_and_tensorboard_curve(tmp_path):
    run = make_run(tmp_path / "r", task="Hopper", seed=3, returns=[1, 2, 3, 4, 5, 6], kl=0.25)
    loaded = R.load_run(run)
    assert loaded.key == ("Hopper-v4", "csac", 3)
    steps, values = loaded.curves["eval/return"]
    np.testing.assert_array_equal(steps, STEPS)
    np.testing.assert_array_equal(values, [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(loaded.curves["train/kl"][1], 0.25)
    assert "eval/length" not in loaded.curves  # only the tags asked for


def test_csv_logger_runs_are_read_too(tmp_path):
    run = make_run(tmp_path / "r", backend="csv", returns=[1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(R.load_run(run).curves["eval/return"][1], [1, 2, 3, 4, 5, 6])


def test_groups_by_env_algorithm_seed_and_sweep_jobs(tmp_path):
    root = tmp_path / "runs"
    make_run(root / "single" / "HalfCheetah-v4" / "csac" / "seed0_x", seed=0, returns=flat(1))
    # A Hydra multirun sweep folder: multirun.yaml and numbered job folders.
    sweep = root / "multirun" / "2026-01-01_00-00-00"
    sweep.mkdir(parents=True)
    (sweep / "multirun.yaml").write_text("hydra: {}\n")
    for num, (task, loss, seed) in enumerate([("Hopper", "csac", 0), ("Hopper", "sac", 0), ("Hopper", "csac", 1)]):
        make_run(sweep / f"{num}_{task}-v4_{loss}_seed{seed}", task=task, loss=loss, seed=seed, returns=flat(num))
    # A folder with a config but no evaluation (e.g. a resumed run's new Hydra folder) is skipped.
    (root / "resumed" / ".hydra").mkdir(parents=True)
    (root / "resumed" / ".hydra" / "config.yaml").write_text(CONFIG.format(
        task="Hopper", loss="csac", seed=5, beta=0.01, prior="soft", backend="tensorboard", subdir="tb"))
    notes = []
    runs = R.discover_runs([root], log=notes.append)
    assert sorted(r.key for r in runs) == [
        ("HalfCheetah-v4", "csac", 0), ("Hopper-v4", "csac", 0), ("Hopper-v4", "csac", 1), ("Hopper-v4", "sac", 0)]
    assert any("resumed" in n and "skipped" in n for n in notes)
    groups = R.group_runs(runs)
    assert {k: [r.seed for r in v] for k, v in groups.items()} == {
        ("HalfCheetah-v4", "csac"): [0], ("Hopper-v4", "csac"): [0, 1], ("Hopper-v4", "sac"): [0]}
    # The sweep folder alone is a valid argument, and so is one job folder.
    assert len(R.discover_runs([sweep])) == 3
    assert len(R.discover_runs([sweep / "0_Hopper-v4_csac_seed0"])) == 1


def test_group_by_config_field_splits_an_ablation(tmp_path):
    sweep = tmp_path / "multirun" / "abl"
    num = 0
    for prior in ("soft", "hard", "step"):
        for seed in (0, 1):
            make_run(sweep / f"{num}_HalfCheetah-v4_csac_seed{seed}", seed=seed, prior=prior,
                     returns=flat(seed + 1), kl={"soft": 0.1, "hard": 0.2, "step": 0.3}[prior])
            num += 1
    make_run(sweep / f"{num}_HalfCheetah-v4_sac_seed0", loss="sac", seed=0, returns=flat(7))
    # Without --group-by the three schedules share one label: one run per seed survives.
    notes = []
    assert len(R.discover_runs([sweep], log=notes.append)) == 3
    assert sum("duplicate" in n for n in notes) == 4
    runs = R.discover_runs([sweep], group_by=["loss.prior_update"])
    algos = {r.algorithm for r in runs}
    assert algos == {"csac (prior_update=soft)", "csac (prior_update=hard)", "csac (prior_update=step)",
                     "sac (prior_update=soft)"}
    summaries = {s.algorithm: s for s in R.summarize(runs, reps=500)}
    assert summaries["csac (prior_update=hard)"].n == 2
    assert summaries["csac (prior_update=hard)"].kl == pytest.approx(0.2)
    assert summaries["csac (prior_update=step)"].kl == pytest.approx(0.3)
    table = R.markdown_table(list(summaries.values()))
    assert "mean KL" in table and "0.3000" in table
    beta_runs = R.discover_runs([sweep], group_by=["loss.beta"], keep_duplicates=True)
    assert {r.algorithm for r in beta_runs} == {"csac (beta=0.01)", "sac (beta=0.01)"}


def test_duplicate_seed_keeps_the_longest_run(tmp_path):
    make_run(tmp_path / "a", seed=0, returns=[1, 2, 3], steps=STEPS[:3])
    make_run(tmp_path / "b", seed=0, returns=flat(9))
    (run,) = R.discover_runs([tmp_path], log=lambda _: None)
    assert run.run_dir.endswith("b")
    assert len(R.discover_runs([tmp_path], keep_duplicates=True)) == 2


def test_discover_runs_reads_the_extra_tags_asked_for(tmp_path):
    make_run(tmp_path / "a", seed=0, returns=flat(5))  # make_run logs eval/length = 1000 at each step
    (plain,) = R.discover_runs([tmp_path], log=lambda _: None)
    (run,) = R.discover_runs([tmp_path], extra_tags=["eval/length"], log=lambda _: None)
    assert "eval/length" not in plain.curves
    steps, lengths = run.curves["eval/length"]
    assert list(steps) == STEPS and set(lengths) == {1000.0}


def test_final_return_table_known_values(five_seeds):
    runs = R.discover_runs([five_seeds])
    summaries = {s.algorithm: s for s in R.summarize(runs, last_k=5, reps=2000)}
    csac, sac = summaries["csac"], summaries["sac"]
    assert csac.n == 5 and csac.seeds == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(csac.finals, [1, 2, 3, 4, 100])
    finals = np.array([1, 2, 3, 4, 100.0])
    assert csac.mean == pytest.approx(22.0)
    assert csac.std == pytest.approx(math.sqrt(((finals - 22) ** 2).sum() / 4))  # 43.6463...
    # IQM = 25 % trimmed mean: floor(0.25 * 5) = 1 score cut at each end -> mean(2, 3, 4) = 3.
    assert csac.iqm == pytest.approx(3.0)
    assert csac.ci_low <= csac.iqm <= csac.ci_high
    assert csac.ci_low >= 1 and csac.ci_high <= 100 and csac.ci_high > csac.ci_low
    # 3 seeds: floor(0.75) = 0 cut, the IQM is the mean.
    assert sac.mean == pytest.approx(20.0) and sac.std == pytest.approx(10.0) and sac.iqm == pytest.approx(20.0)
    assert sac.ci_low <= 20 <= sac.ci_high
    assert csac.kl == pytest.approx(0.5) and sac.kl is None
    assert csac.frames == (60_000, 60_000)
    table = R.markdown_table(list(summaries.values()))
    assert "| HalfCheetah-v4 | csac | 5 | 60,000 | 22.0 ± 43.6 | 3.0 [" in table
    assert "| HalfCheetah-v4 | sac | 3 | 60,000 | 20.0 ± 10.0 | 20.0 [" in table


def test_a_success_rate_metric_is_summarised_with_two_decimals_and_named_in_the_note(tmp_path):
    rates = {0: [0.0, 0.2, 0.6, 0.8, 0.9, 1.0], 1: [0.0, 0.1, 0.3, 0.5, 0.7, 0.8]}
    for seed, values in rates.items():
        make_run(tmp_path / f"s{seed}", seed=seed, returns=flat(-5),
                 extra={"eval/success_rate": list(zip(STEPS, values))})
    runs = R.discover_runs([tmp_path], metric="eval/success_rate")
    (summary,) = R.summarize(runs, metric="eval/success_rate", last_k=2, reps=500)
    np.testing.assert_allclose(summary.finals, [0.95, 0.75])
    table = R.markdown_table([summary], last_k=2, metric="eval/success_rate")
    assert f"| 0.85 ± {np.std([0.95, 0.75], ddof=1):.2f} | 0.85 [" in table
    assert "Final eval/success_rate: mean of the last 2 evaluations" in table
    notes = R.comparison_table(runs, [summary], reach={"HalfCheetah-v4": 0.9}, metric="eval/success_rate", reps=500)
    assert "at or above the eval/success_rate named" in notes
    # Seed 0 logs 0.9 at 50k: stored as float32(0.9) < 0.9, it still counts as reaching 0.9.
    assert "| HalfCheetah-v4 | csac | 50,000 (1/2 reached 0.9) |" in notes
    # Returns keep one decimal.
    returns = R.summarize(R.discover_runs([tmp_path]), last_k=2, reps=500)
    assert "| -5.0 ± 0.0 |" in R.markdown_table(returns, last_k=2)


def test_iqm_trims_a_quarter_at_each_end_and_final_return_averages_the_last_k():
    assert R.iqm_with_ci(np.arange(1, 9), reps=500)[0] == pytest.approx(4.5)  # mean(3, 4, 5, 6)
    iqm, lo, hi = R.iqm_with_ci([7.0])  # one seed: no interval
    assert iqm == 7.0 and math.isnan(lo) and math.isnan(hi)
    run = R.Run("E", "a", 0, "r", {"eval/return": (np.arange(6.0), np.array([0, 0, 0, 10, 20, 30.0]))})
    assert R.final_returns([run], last_k=2)[0] == 25.0
    assert R.final_returns([run], last_k=100)[0] == 10.0  # fewer evaluations than k: all of them


def test_mean_curve_interpolates_onto_a_common_grid():
    a = R.Run("E", "x", 0, "a", {"eval/return": (np.array([0.0, 10, 20]), np.array([0.0, 10, 20]))})
    b = R.Run("E", "x", 1, "b", {"eval/return": (np.array([5.0, 15, 25]), np.array([10.0, 20, 30]))})
    grid, mean, lo, hi = R.mean_curve([a, b])
    np.testing.assert_array_equal(grid, [5, 10, 15, 20])  # only where both seeds have data
    # a(t) = t, b(t) = t + 5 on [5, 25]  ->  mean = t + 2.5
    np.testing.assert_allclose(mean, grid + 2.5)
    assert np.all(lo < mean) and np.all(hi > mean)
    np.testing.assert_allclose(hi - mean, mean - lo)


def test_outputs_pngs_and_csv_round_trip(five_seeds, tmp_path):
    make_run(five_seeds / "Hopper-v4" / "csac" / "seed0_2026", task="Hopper", seed=0, returns=flat(5))
    out = tmp_path / "results"
    runs = R.discover_runs([five_seeds])
    res = R.write_results(runs, out, reps=1000)
    names = sorted(p.name for p in res["pngs"])
    assert names == ["curves_HalfCheetah-v4.png", "curves_Hopper-v4.png", "kl_HalfCheetah-v4.png"]
    for p in res["pngs"]:
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 1000
    rows = list(csv.DictReader(open(out / "curves.csv")))
    assert set(rows[0]) == set(R.CSV_COLUMNS)
    assert len([r for r in rows if r["tag"] == "eval/return"]) == 9 * len(STEPS)
    assert {r["run_dir"] for r in rows} == {r.run_dir for r in runs}
    table = (out / "results.md").read_text()
    assert ("Protocol (from the runs' configs): 5 deterministic evaluation episodes every 10000 env frames "
            "and at the end; total_frames 60000; max_episode_steps 1000; seeds 0-4.") in table
    meta = list(csv.DictReader(open(out / "runs.csv")))
    assert len(meta) == 9 and {m["loss.prior_update"] for m in meta} == {"soft"}
    # Regenerating from the CSV alone gives the same table.
    again = R.read_curves_csv(out / "curves.csv")
    assert sorted(r.key for r in again) == sorted(r.key for r in runs)
    out2 = tmp_path / "from_csv"
    res2 = R.write_results(again, out2, reps=1000)
    assert (out2 / "results.md").read_text() == table
    assert (out2 / "curves.csv").read_text() == (out / "curves.csv").read_text()
    assert sorted(p.name for p in res2["pngs"]) == names
    for name in names:  # the same plots, byte for byte
        assert (out2 / name).read_bytes() == (out / name).read_bytes(), name
    summary = list(csv.DictReader(open(out / "summary.csv")))
    assert [float(s["iqm"]) for s in summary if s["algorithm"] == "csac" and s["env"] == "HalfCheetah-v4"] == [3.0]


def _load_cli():
    """recipes/results.py as a module, to call its main() in-process (saves an interpreter start)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("results_cli", CLI)
    cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cli)
    return cli


def test_command_line_writes_the_table_and_regenerates_it_from_the_csv(five_seeds, tmp_path, capsys):
    """``recipes/results.py``'s main() (the script itself runs in the joblib sweep test)."""
    out = tmp_path / "cli"
    cli = _load_cli()
    assert cli.main([str(five_seeds), "--out", str(out), "--last-k", "5", "--reps", "1000"]) == 0
    assert "| HalfCheetah-v4 | csac | 5 |" in capsys.readouterr().out
    table = (out / "results.md").read_text()
    csv_text = (out / "curves.csv").read_text()
    (out / "results.md").unlink()
    (out / "curves_HalfCheetah-v4.png").unlink()
    assert cli.main(["--from-csv", str(out / "curves.csv"), "--out", str(out), "--reps", "1000"]) == 0
    assert (out / "results.md").read_text() == table
    assert (out / "curves.csv").read_text() == csv_text  # not rewritten in place
    assert (out / "curves_HalfCheetah-v4.png").read_bytes()[:8] == PNG_MAGIC
    assert cli.main([str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert "no such run" in capsys.readouterr().err
    assert cli.main(["--from-csv", str(out / "curves.csv"), "--group-by", "loss.beta", "--out", str(out),
                     "--reps", "1000"]) == 0
    assert "keeps the labels" in capsys.readouterr().err  # a CSV's labels are fixed
    assert (out / "results.md").read_text() == table
    with pytest.raises(SystemExit):
        cli.main(["--out", str(out)])  # nothing to read


def test_from_csv_and_new_run_folders_merge_into_one_table(five_seeds, tmp_path, capsys):
    """Earlier results kept only as a CSV plus new run folders: one table, the new seed added, and a
    run present in both counted once."""
    cli = _load_cli()
    old = tmp_path / "old"
    assert cli.main([str(five_seeds), "--out", str(old), "--reps", "1000"]) == 0
    new = tmp_path / "new"
    make_run(new / "sac_seed3", loss="sac", seed=3, returns=flat(40))
    out = tmp_path / "merged"
    again = five_seeds / "HalfCheetah-v4" / "sac" / "seed0_2026"  # already in the CSV
    assert cli.main(["--from-csv", str(old / "curves.csv"), str(new), str(again), "--out", str(out),
                     "--reps", "1000"]) == 0
    captured = capsys.readouterr()
    assert "| HalfCheetah-v4 | sac | 4 |" in captured.out
    assert "duplicate" not in captured.err  # the same folder from the CSV and its events: one run
    runs = R.read_curves_csv(out / "curves.csv")
    sac = sorted(r.seed for r in runs if r.algorithm == "sac")
    assert sac == [0, 1, 2, 3]
    assert R.final_returns([r for r in runs if r.algorithm == "sac" and r.seed == 3], last_k=1).tolist() == [40.0]


def test_resumed_run_appends_a_second_event_file(tmp_path):
    """A resumed run writes a new event file in the same folder; re-logged steps keep the new value."""
    from torch.utils.tensorboard import SummaryWriter

    run = make_run(tmp_path / "r", seed=0, returns=[1, 2, 3], steps=[10_000, 20_000, 30_000])
    (exp,) = (run / "tb").iterdir()
    writer = SummaryWriter(log_dir=str(exp))
    for step, value in [(30_000, 33.0), (40_000, 4.0)]:
        writer.add_scalar("eval/return", value, global_step=step)
    writer.close()
    assert len(list(exp.glob("events.out.tfevents.*"))) == 2
    steps, values = R.load_run(run).curves["eval/return"]
    np.testing.assert_array_equal(steps, [10_000, 20_000, 30_000, 40_000])
    np.testing.assert_array_equal(values, [1, 2, 33, 4])


def test_a_resumed_runs_purge_marker_drops_what_was_logged_after_its_checkpoint(tmp_path):
    """Killed after logging 30k, resumed from the 10k checkpoint (the recipe's logger writes with
    SummaryWriter(purge_step=10_001)), then stopped at 20k: the 30k point of the lost part is not
    part of the curve, as TensorBoard hides it too."""
    import time

    from torch.utils.tensorboard import SummaryWriter

    run = make_run(tmp_path / "r", seed=0, returns=[1, 2, 3], steps=[10_000, 20_000, 30_000])
    (exp,) = (run / "tb").iterdir()
    time.sleep(1.1)  # event file names carry their creation second
    writer = SummaryWriter(log_dir=str(exp), purge_step=10_001)
    writer.add_scalar("eval/return", 22.0, global_step=20_000)
    writer.close()
    steps, values = R.load_run(run).curves["eval/return"]
    np.testing.assert_array_equal(steps, [10_000, 20_000])
    np.testing.assert_array_equal(values, [1, 22])


def test_max_frames_cuts_every_curve_before_the_final_return(tmp_path):
    run = make_run(tmp_path / "r", returns=[1.0, 2.0, 3.0, 4.0, 5.0, 600.0], kl=0.5)
    (cut,) = R.truncate_runs([R.load_run(run)], 45_000)
    steps, values = cut.curves["eval/return"]
    assert list(steps) == STEPS[:4] and list(values) == [1.0, 2.0, 3.0, 4.0]
    assert list(cut.curves["train/kl"][0]) == STEPS[:4]
    assert R.final_returns([cut], last_k=2)[0] == 3.5  # not touched by the 600 after 45k


def test_shift_response_measures_return_before_dip_and_frames_to_recover(tmp_path):
    steps = np.arange(0.0, 70_000, 10_000)  # evaluations every 10k frames, a change at 35k
    quick = R.Run("E", "csac", 0, "a", {"eval/return": (steps, np.array([0, 50, 90, 100, 60, 96, 40.0]))})
    never = R.Run("E", "sac", 1, "b", {"eval/return": (steps, np.array([0, 50, 90, -100, -300, -110, -200.0]))})
    late = R.Run("E", "sac", 2, "c", {"eval/return": (steps[:4], np.array([0, 1, 2, 3.0]))})  # ends at 30k
    responses = R.shift_response([quick, never, late], 35_000)
    assert [r.run.seed for r in responses] == [0, 1]  # no evaluation after the change: left out
    first, second = responses
    # Before = 100 (at 30k); 96 >= 95 at 50k: recovered 15k frames after the change; the dip on the
    # way is 60 (the 40 after recovery does not count).
    assert (first.before, first.dip, first.recovery) == (100.0, 60.0, 15_000.0)
    # A negative return: the threshold is -105, never reached again; the dip is the lowest after.
    assert (second.before, second.dip, second.recovery) == (-100.0, -300.0, None)
    table = R.shift_table([quick, never, late], 35_000)
    assert "| E | csac | 1 | 100.0 | 60.0 | 40.0 % | 0: 15,000 | 1/1 |" in table
    assert "| E | sac | 1 | -100.0 | -300.0 | 200.0 % | 1: never | 0/1 |" in table
    # An evaluation at the change frame counts as after a shift, as before a fork.
    assert R.shift_response([quick], 30_000)[0].before == 90.0
    forked = R.shift_response([quick], 30_000, evaluated_after=False)[0]
    assert (forked.before, forked.dip, forked.recovery) == (100.0, 60.0, 20_000.0)
    # The command line writes it next to the results table.
    run_dir = tmp_path / "runs"
    make_run(run_dir / "s0", seed=0, returns=[0, 1000, 2000, 1000, 1500, 2000])  # at 10k ... 60k
    cli = _load_cli()
    assert cli.main([str(run_dir), "--out", str(tmp_path / "out"), "--reps", "100", "--shift-at", "35000"]) == 0
    assert "| HalfCheetah-v4 | csac | 1 | 2000.0 | 1000.0 | 50.0 % | 0: 25,000 | 1/1 |" in (
        tmp_path / "out" / "recovery.md").read_text()


def test_probability_of_improvement_counts_pairs_with_ties_as_half():
    """P(X > Y) over all seed pairs: [3, 4] against [1, 2, 3.5] wins 2 of 3 and 3 of 3 pairs."""
    p, lo, hi = R.probability_of_improvement([3.0, 4.0], [1.0, 2.0, 3.5], reps=2000)
    assert p == pytest.approx(5 / 6) and 0.0 <= lo <= p <= hi <= 1.0
    assert R.probability_of_improvement([1.0, 2.0], [1.0, 2.0], reps=500)[0] == pytest.approx(0.5)
    assert R.probability_of_improvement([5.0, 6.0], [1.0, 2.0], reps=500)[:3] == (1.0, 1.0, 1.0)


def test_bootstrap_statistics_equal_rliables_to_the_bit():
    """The fast IQM and P(X > Y) return rliable's values exactly (ties, 1 to 10 seeds, equal sets),
    so the CIs through rliable's bootstrap are the ones rliable's own statistics give."""
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(0)
    for n in range(1, 11):
        for m in (1, 3, 5, 10):
            x = rng.integers(0, 6, size=(n, 1)).astype(float) * 250.0 + rng.random((n, 1)) * (n % 2)
            y = rng.integers(0, 6, size=(m, 1)).astype(float) * 250.0
            assert R.interquartile_mean(x) == metrics.aggregate_iqm(x)
            assert R.improvement_probability(x, y) == metrics.probability_of_improvement(x, y)
    same = np.array([[1.0], [2.0], [2.0]])
    assert R.improvement_probability(same, same.copy()) == 0.5 == metrics.probability_of_improvement(same, same)
    x, y = rng.normal(size=(5, 1)), rng.normal(size=(6, 1))
    for ours, theirs, data in [
        (R.interquartile_mean, metrics.aggregate_iqm, {"k": x}),
        (R.improvement_probability, metrics.probability_of_improvement, {"k": (x, y)}),
    ]:
        runs = []
        for statistic in (ours, theirs):
            np.random.seed(3)  # rliable's StratifiedBootstrap draws from the global np.random
            runs.append(rly.get_interval_estimates(data, lambda *a, f=statistic: np.array([f(*a)]), reps=300)[1]["k"])
        np.testing.assert_array_equal(runs[0], runs[1])


def test_frames_to_reach_is_the_first_evaluation_at_or_above_the_return(tmp_path):
    run = R.load_run(make_run(tmp_path / "r", returns=[0.0, 5.0, 12.0, 8.0, 15.0, 20.0]))
    assert R.frames_to_reach(run, 10.0) == 30_000
    assert R.frames_to_reach(run, 5.0) == 20_000
    assert R.frames_to_reach(run, 99.0) is None


def test_comparison_table_and_reference_curve_through_the_command_line(five_seeds, tmp_path, capsys):
    """--baseline adds P(final > baseline) per algorithm, --reach the frames each group took to
    reach a return, --reference draws a published curve on the return plot."""
    reference = tmp_path / "reference.csv"
    reference.write_text("env,step,mean,std,seeds,label\n"
                         + "".join(f"HalfCheetah-v4,{s},{s / 1000},1.0,10,published\n" for s in STEPS))
    out = tmp_path / "cmp"
    cli = _load_cli()
    assert cli.main([str(five_seeds), "--out", str(out), "--reps", "1000", "--baseline", "sac",
                     "--reach", "HalfCheetah-v4=25", "--reference", str(reference)]) == 0
    table = (out / "results.md").read_text()
    # csac finals 1, 2, 3, 4, 100 against sac's 10, 20, 30: only the 100 wins (3 of 15 pairs).
    csac_row = next(line for line in table.splitlines() if line.startswith("| HalfCheetah-v4 | csac | 0."))
    assert csac_row.startswith("| HalfCheetah-v4 | csac | 0.20 [") and csac_row.endswith("| 20,000 (1/5 reached 25) |")
    assert "| HalfCheetah-v4 | sac | – | 20,000 (1/3 reached 25) |" in table  # only the seed ending at 30
    assert (out / "curves_HalfCheetah-v4.png").read_bytes()[:8] == PNG_MAGIC
    curves = R.read_reference_csv(reference)
    assert list(curves) == ["HalfCheetah-v4"] and curves["HalfCheetah-v4"][3] == "published"
    with pytest.raises(SystemExit):
        cli.main([str(five_seeds), "--out", str(out), "--reach", "HalfCheetah-v4"])
    assert "expected ENV=RETURN" in capsys.readouterr().err


def test_each_baseline_gets_its_own_probability_column_and_an_unknown_one_is_refused(
    five_seeds, tmp_path, capsys, monkeypatch
):
    """Two --baseline flags: one P column each (an algorithm against itself is a dash); a name that
    is no algorithm of the runs fails in one line listing the ones there are, before any summary
    or bootstrap is computed."""
    out = tmp_path / "two"
    cli = _load_cli()
    assert cli.main([str(five_seeds), "--out", str(out), "--reps", "1000", "--baseline", "sac",
                     "--baseline", "csac"]) == 0
    table = (out / "results.md").read_text()
    assert "| env | algorithm | P(final > sac) [95% CI] | P(final > csac) [95% CI] |" in table
    # sac's 10, 20, 30 against csac's 1, 2, 3, 4, 100: sac wins 12 of the 15 pairs.
    comparison = table.split("P(final > sac) [95% CI]", 1)[1]
    sac_row = next(line for line in comparison.splitlines() if line.startswith("| HalfCheetah-v4 | sac |"))
    assert sac_row.startswith("| HalfCheetah-v4 | sac | – | 0.80 [")
    csac_row = next(line for line in comparison.splitlines() if line.startswith("| HalfCheetah-v4 | csac |"))
    assert csac_row.startswith("| HalfCheetah-v4 | csac | 0.20 [") and csac_row.endswith("| – |")
    capsys.readouterr()

    def no_bootstrap(*args, **kwargs):
        raise AssertionError("summarised before the baseline was checked")

    monkeypatch.setattr(R, "summarize", no_bootstrap)
    assert cli.main([str(five_seeds), "--out", str(tmp_path / "bad"), "--reps", "100", "--baseline", "sca"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: baseline 'sca' is not an algorithm of these runs; they are: 'csac', 'sac'"]
