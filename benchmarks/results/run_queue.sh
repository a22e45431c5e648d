#!/usr/bin/env bash
# Runs every line of queue.txt (or of $QUEUE) through recipes/train.py, two at a time (one core each), into
# RUNS_DIR (default runs/results). A run that finished (DONE marker) or whose folder is committed
# in benchmarks/results/runs/ is skipped, so the queue can be restarted, also on a fresh machine. Common settings: evaluation every 5k frames (5 deterministic episodes), no progress bar.
set -u
cd "$(dirname "$0")/../.."
RUNS_DIR=${RUNS_DIR:-runs/results}
JOBS=${JOBS:-2}
mkdir -p "$RUNS_DIR"
run_one() {
  name=$1; shift
  dir=$RUNS_DIR/$name
  # Done already: finished here, committed as a folder, or (runs from before the folders were
  # committed) listed in a committed runs.csv.
  [ -f "$dir/DONE" ] || [ -d "benchmarks/results/runs/$name" ] && exit 0
  grep -qs "benchmarks/results/runs/$name," benchmarks/results/*/runs.csv && exit 0
  rm -rf "$dir"
  # The defaults these runs were made with (γ 0.99, α from 1.0 towards -dim(A), critics at 3e-4,
  # an eager update, as their .hydra/config.yaml records); the recipe's have changed since.
  python recipes/train.py loss.gamma=0.99 loss.alpha_init=1.0 loss.target_entropy_per_action_dim=-1.0 \
    optim.lr_critic=3e-4 compile.enabled=false \
    "$@" eval.every_frames=5000 progress_bar=false hydra.run.dir="$dir" \
    >"$RUNS_DIR/$name.log" 2>&1 && touch "$dir/DONE"
}
export -f run_one; export RUNS_DIR
grep -v '^#' "${QUEUE:-benchmarks/results/queue.txt}" | grep -v '^\s*$' | xargs -P "$JOBS" -L 1 bash -c 'run_one "$@"' _
