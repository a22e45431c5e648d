"""Training runs of ``recipes/train.py`` on tiny budgets (Pendulum, a short HalfCheetah).

Most runs call the recipe's ``train`` in this process on a config composed as the command line
composes it (``recipe_helpers.train_in_process``). The command line itself runs in a subprocess
where it is what is tested: a complete run, ``resume=``, SIGTERM, the exit status on a failure, a
multirun sweep, and the multi-process collectors.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
import torch
from omegaconf import OmegaConf
from recipe_helpers import TINY, TRAIN, csv_scalar, env, run_train, train_in_process
from torchrl.checkpoint import Checkpoint

from csac_recipe.checkpoint import load_run, read_run_state, resolve_checkpoint_path


def _checkpoints(run_dir):
    return sorted(p.name for p in (run_dir / "checkpoints").glob("checkpoint-*"))


def _assert_trained(run, frames: int = 400):
    """The run's last checkpoint is at ``frames``, it evaluated, learned, and its critic loss stayed finite."""
    assert _checkpoints(run)[-1] == f"checkpoint-{frames:012d}"
    assert csv_scalar(run, "eval/return")
    assert csv_scalar(run, "train/updates")[-1][1] > 0
    assert torch.isfinite(torch.tensor([v for _, v in csv_scalar(run, "loss/loss_qvalue")])).all()


# ---------------------------------------------------------------------------------------------
# In this process
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("loss", ["csac", "sac", "td3", "csac eval.action=mode", "sac replay_buffer=ere",
                                  "csac loss.n_steps=3", "td3 loss.n_steps=3", "sac loss.alpha_tuning=meta"])
def test_tiny_run_of_each_loss_trains_evaluates_and_checkpoints(tmp_path, loss):
    run = tmp_path / "run"
    summary = train_in_process(run, *TINY, *f"loss={loss}".split())
    assert (summary["frames"], summary["updates"], summary["stopped_by"]) == (400, 300, "done")
    _assert_trained(run)


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("loss", ["csac", "td3"])
def test_compiled_run_writes_every_checkpoint(tmp_path, loss):
    """A compiled update (module guards off, the default) must not corrupt the loss state that
    checkpoints save: SACLoss's lazily registered target-entropy buffer once vanished after the
    first checkpoint of a compiled run."""
    import torch._dynamo

    torch._dynamo.reset()  # compile this run's update from scratch, not against an earlier test's cache
    run = tmp_path / "run"
    try:
        summary = train_in_process(run, *TINY, f"loss={loss}", "compile.enabled=true", "total_frames=600",
                                   "checkpoint.every_frames=200")
    finally:
        torch._dynamo.reset()
    assert summary["frames"] == 600 and summary["stopped_by"] == "done"
    # saved at 200, 400 and 600; checkpoint.keep_last=2 keeps the last two
    assert _checkpoints(run) == ["checkpoint-000000000400", "checkpoint-000000000600"]
    for name in _checkpoints(run):
        load_run(run / "checkpoints" / name)  # every tensor of every checkpoint loads


def test_mujoco_eval_runs_a_complete_time_limited_episode(tmp_path):
    run = tmp_path / "run"
    summary = train_in_process(
        run, *TINY, "env=halfcheetah", "env.max_episode_steps=100", "total_frames=300",
        "collector.init_random_frames=200", "eval.every_frames=300",
    )
    assert summary["frames"] == 300
    ((_, length),) = csv_scalar(run, "eval/length")
    assert length == 100  # a complete (time-limited) episode


@pytest.mark.timeout(400)
def test_resume_loads_the_checkpointed_weights_and_continues_counters_and_logs(tmp_path):
    first = tmp_path / "first"
    train_in_process(first, *TINY, "loss.target_kl=0.02")
    ckpt = resolve_checkpoint_path(first / "checkpoints")
    state = read_run_state(ckpt)
    assert state["frames"] == 400 and state["updates"] == 300  # updates from frame 200 on
    saved = load_run(ckpt)[0].state_dict()
    assert any("prior" in k for k in saved) and "log_beta" in saved

    # Resume with learning rates too small to move a weight: the online networks written at
    # the end must equal the checkpoint's, so the resumed run loaded exactly those weights.
    tiny_lr = [f"optim.{k}=1e-30" for k in ("lr_actor", "lr_critic", "lr_alpha", "lr_beta")]
    proc = run_train(tmp_path / "second", f"resume={first / 'checkpoints'}", "total_frames=600", *tiny_lr)
    assert "finished: 600 frames, 500 updates" in proc.stdout, proc.stdout
    # New checkpoints go next to the resumed one, logs continue in the first run's folder.
    assert _checkpoints(first)[-1] == "checkpoint-000000000600"
    resumed = read_run_state(first / "checkpoints")
    assert resumed["frames"] == 600 and resumed["updates"] == 500
    steps = [s for s, _ in csv_scalar(first, "train/updates")]
    assert steps == sorted(steps) and steps[-1] == 600 and 300 in steps
    final = load_run(first / "checkpoints")[0].state_dict()
    online = [k for k in saved if k.startswith(("actor_network_params", "qvalue_network_params"))]
    assert online
    for key in online:
        torch.testing.assert_close(final[key], saved[key], rtol=0, atol=0, msg=key)
    # ... while the target critics did move on (towards the online ones).
    targets = [k for k in saved if k.startswith("target_qvalue_network_params")]
    assert targets and any(not torch.equal(final[k], saved[k]) for k in targets)


@pytest.mark.timeout(300)
def test_resume_restores_the_replay_buffer_when_saved(tmp_path):
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    first = tmp_path / "first"
    train_in_process(first, *TINY, "checkpoint.include_replay_buffer=true", "eval=none")
    run_train(tmp_path / "second", f"resume={first / 'checkpoints'}", "total_frames=500")
    ckpt = resolve_checkpoint_path(first / "checkpoints")
    (component,) = ckpt.glob("components/*-replay_buffer")
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(10000))
    buffer.load(component)
    assert len(buffer) == 500  # 400 restored + 100 collected after the resume


def test_same_seed_gives_the_same_curves_and_another_seed_does_not(tmp_path):
    tags = ("loss/loss_qvalue", "loss/loss_actor", "train/episode_return", "eval/return")
    curves = []
    for name in ("a", "b"):
        run = tmp_path / name
        train_in_process(run, *TINY, "seed=7")
        curves.append([csv_scalar(run, k) for k in tags])
    assert all(curves[0])  # every tag was logged
    assert curves[0] == curves[1]
    other = tmp_path / "c"
    train_in_process(other, *TINY, "seed=8")
    assert csv_scalar(other, "loss/loss_qvalue") != curves[0][0]


def test_tensorboard_logger_writes_the_named_scalars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = tmp_path / "run"
    train_in_process(run, *TINY, "logger=tensorboard", "logger.every_frames=100")
    (events_dir,) = {p.parent for p in run.glob("tb/**/events.out.tfevents.*")}
    acc = EventAccumulator(str(events_dir))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = {
        "train/episode_return", "train/episode_length", "eval/return",
        "loss/loss_actor", "loss/loss_qvalue", "loss/loss_alpha",
        "train/alpha", "train/beta", "train/kl", "train/entropy", "train/q0_mean", "train/q1_mean",
        "perf/fps", "time/collect", "time/sample", "time/update", "time/eval",
    }
    assert expected <= tags, expected - tags


# ---------------------------------------------------------------------------------------------
# The command line, in a subprocess
# ---------------------------------------------------------------------------------------------


@pytest.mark.timeout(300)
def test_command_line_run_finishes_with_its_summary_config_logs_and_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = run_train(run, *TINY)
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("finished:")]
    assert line.startswith("finished: 400 frames, 300 updates, eval return ") and "stopped by done" in line, line
    assert line.endswith(str(run / "checkpoints" / "checkpoint-000000000400")), line
    saved = OmegaConf.load(run / ".hydra" / "config.yaml")  # Hydra's copy of the composed config
    assert (saved.env.task, saved.total_frames, saved.loss.name) == ("Pendulum", 400, "csac")
    _assert_trained(run)


@pytest.mark.timeout(300)
def test_sigterm_leaves_a_loadable_checkpoint_and_exits_143(tmp_path):
    run = tmp_path / "run"
    overrides = [*TINY, "total_frames=1000000", "compile.enabled=false",  # a long run, started at once
                 "checkpoint.every_frames=0", "eval.every_frames=0", "eval.episodes=0"]
    proc = subprocess.Popen(
        [sys.executable, str(TRAIN), *overrides, f"hydra.run.dir={run}"],
        cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.time() + 120
        while not list(run.glob("csv/*/scalars/train/updates.csv")):  # training has started
            assert proc.poll() is None, proc.communicate()[1][-3000:]
            assert time.time() < deadline, "training did not start"
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, err[-3000:]  # a stop is not a finished run
    assert "no evaluation yet, stopped by SIGTERM" in out  # evaluations are off: no return to report
    ckpt = resolve_checkpoint_path(run / "checkpoints")
    frames = read_run_state(ckpt)["frames"]
    assert 200 <= frames < 1000000
    loss, _ = load_run(ckpt)  # loads every tensor
    assert Checkpoint.manifest(ckpt)["metadata"]["step"] == frames


@pytest.mark.timeout(300)
def test_nan_loss_exits_1_with_one_line_naming_the_term_and_keeps_the_last_good_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = run_train(run, *TINY, "total_frames=800", "debug.nan_at_frame=500", check=False)
    assert proc.returncode == 1
    last = [line for line in proc.stderr.splitlines() if line.strip()][-1]
    assert last.startswith("error: non-finite loss loss_") and "at frame 500" in last, last
    assert "last good checkpoint:" in last and "checkpoint-000000000400" in last
    assert "Traceback" not in proc.stderr
    assert _checkpoints(run) == ["checkpoint-000000000200", "checkpoint-000000000400"]  # none after the NaN


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_multirun_sweep_runs_one_job_per_seed(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(TRAIN), "-m", *TINY, "seed=0,1", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=380)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir() and (p / "checkpoints").exists())
    assert [p.name for p in jobs] == ["0_Pendulum-v1_csac_seed0", "1_Pendulum-v1_csac_seed1"]
    assert proc.stdout.count("finished: 400 frames") == 2
    assert csv_scalar(jobs[0], "loss/loss_qvalue") != csv_scalar(jobs[1], "loss/loss_qvalue")


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("collector", ["multi_sync", "multi_async"])
@pytest.mark.parametrize("loss", ["csac", "sac", "td3"])
def test_tiny_run_of_each_loss_with_a_multiprocess_collector(tmp_path, loss, collector):
    run = tmp_path / "run"
    proc = run_train(run, *TINY, f"loss={loss}", f"collector={collector}")
    assert "finished: 400 frames" in proc.stdout, proc.stdout
    _assert_trained(run)


@pytest.mark.parametrize("loss", ["discrete_csac", "discrete_sac"])
def test_tiny_cartpole_run_of_each_discrete_loss(tmp_path, loss):
    run = tmp_path / "run"
    summary = train_in_process(run, *TINY, "env=cartpole", f"loss={loss}")
    assert summary["frames"] == 400
    _assert_trained(run)
    if loss == "discrete_csac":
        assert csv_scalar(run, "train/kl")


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_discrete_csac_learns_cartpole_within_6000_frames(tmp_path):
    """A random policy balances CartPole for about 20 steps; 150 over five deterministic episodes
    is a policy that balances, not luck."""
    run = tmp_path / "run"
    train_in_process(run, "env=cartpole", "loss=discrete_csac", "total_frames=6000",
                     "collector.init_random_frames=1000", "collector.frames_per_batch=500",
                     "network.hidden_sizes=[64,64]", "eval.every_frames=1000", "eval.episodes=5",
                     "logger=csv", "progress_bar=false", "compile.enabled=false")
    assert csv_scalar(run, "eval/return")[-1][1] > 150.0
