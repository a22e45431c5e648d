#!/usr/bin/env bash
# Runs the lines of queue.txt, $JOBS at a time (one core each), into $RUNS_DIR (default
# runs/sample_efficiency). Each line is `<name> recipe <overrides>` or `<name> plain <args>`
# (benchmarks/plain_sac.py). The file is re-read after every run, so lines can be appended while
# it works; a run committed under runs/ here with its DONE marker is skipped (a committed run
# without it, stopped early, runs again). A line's own eval.every_frames overrides the 5000 default.
set -u
cd "$(dirname "$0")/../.."
RUNS_DIR=$(realpath -m "${RUNS_DIR:-runs/sample_efficiency}")
QUEUE=$(realpath "${QUEUE:-benchmarks/sample_efficiency/queue.txt}")
JOBS=${JOBS:-2}
mkdir -p "$RUNS_DIR"
worker() {
  while true; do
    picked=""
    while read -r name kind args; do
      [ -z "$name" ] || [[ $name == \#* ]] && continue
      [ -f "benchmarks/sample_efficiency/runs/$name/DONE" ] && continue   # committed and finished
      mkdir "$RUNS_DIR/$name.claim" 2>/dev/null || continue   # atomic: one worker per run
      picked="$name"; break
    done < "$QUEUE"
    [ -z "$picked" ] && return 0
    # Never more than $JOBS training processes on the machine, whoever started them.
    while [ "$(pgrep -fc 'runs/sample_efficiency/')" -ge "$JOBS" ]; do sleep 20; done
    dir=$RUNS_DIR/$picked
    rm -rf "$dir"
    if [ "$kind" = plain ]; then
      python benchmarks/plain_sac.py $args --out "$dir" >"$RUNS_DIR/$picked.log" 2>&1 && touch "$dir/DONE"
    else
      python recipes/train.py eval.every_frames=5000 $args progress_bar=false hydra.run.dir="$dir" \
        >"$RUNS_DIR/$picked.log" 2>&1 && touch "$dir/DONE"
    fi
  done
}
for _ in $(seq "$JOBS"); do worker & done
wait
