#!/usr/bin/env bash
# Forks finished runs of run_queue.sh at one of their checkpoints and trains each fork on, in its
# own run folder, two at a time (one core each). Every line of forks.txt (or of $FORKS) reads
#   <fork name> <source run name> <checkpoint frames> <overrides...>
# The fork folder gets the source's .hydra and TensorBoard events (so its curves start at 0) and
# the checkpoint, whose recorded run folder is pointed at the fork: a resumed run writes its logs
# there. The replay buffer is not in the checkpoints, so each fork learns on from a fresh buffer.
# Forks run compiled (the same update up to float rounding, at 1.4x the speed). A fork that finished (DONE) or whose folder
# is committed in benchmarks/results/runs/ is skipped.
set -u
cd "$(dirname "$0")/../.."
RUNS_DIR=${RUNS_DIR:-runs/results}
JOBS=${JOBS:-2}
fork_one() {
  name=$1 source=$2 frames=$3; shift 3
  dir=$RUNS_DIR/$name src=$RUNS_DIR/$source
  ckpt=checkpoints/checkpoint-$(printf %012d "$frames")
  [ -f "$dir/DONE" ] || [ -d "benchmarks/results/runs/$name" ] && exit 0
  [ -d "$src/$ckpt" ] || { echo "$name: no $src/$ckpt" >&2; exit 1; }
  rm -rf "$dir" && mkdir -p "$dir/checkpoints"
  cp -r "$src/.hydra" "$src/tb" "$dir/" && cp -r "$src/$ckpt" "$dir/$ckpt"
  # Point the copied checkpoint at the fork's folder (and update its inventory, so it stays intact).
  python -c 'import sys; from torchrl_csac.recipe.checkpoint import set_run_folder; set_run_folder(*sys.argv[1:])' \
    "$dir/$ckpt" "$dir" || exit 1
  python recipes/train.py resume="$dir/$ckpt" "$@" compile.enabled=true eval.every_frames=5000 \
    progress_bar=false hydra.run.dir="$dir" hydra.output_subdir=.hydra_resume \
    >"$RUNS_DIR/$name.log" 2>&1 || exit 1
  # The results tool labels a run by .hydra/config.yaml: write the config the fork trained with.
  python - "$dir" <<'PY' && touch "$dir/DONE"
import sys
from pathlib import Path
from omegaconf import OmegaConf
from torchrl.checkpoint import Checkpoint
from torchrl_csac.recipe.checkpoint import resolve_checkpoint_path
run = Path(sys.argv[1])
cfg = Checkpoint.read_component(resolve_checkpoint_path(run / "checkpoints"), "config")
OmegaConf.save(OmegaConf.create(cfg), run / ".hydra" / "config.yaml")
PY
}
export -f fork_one; export RUNS_DIR
grep -v '^#' "${FORKS:-benchmarks/results/forks.txt}" | grep -v '^\s*$' | xargs -P "$JOBS" -L 1 bash -c 'fork_one "$@"' _
