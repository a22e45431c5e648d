#!/usr/bin/env bash
# Runs the lines of queue.txt, $JOBS at a time (one core each), into $RUNS_DIR (default
# runs/sample_efficiency). Each line is `<name> recipe <overrides>` or `<name> plain <args>`
# (benchmarks/plain_sac.py). The file is re-read after every run, so lines can be appended while
# it works; a run committed under runs/ here with its DONE marker is skipped (a committed run
# without it, stopped early, runs again). A line's own eval.every_frames overrides the 5000 default.
#
# Runs longer than the machine is free: STOP_AT (a time `date -d` reads, e.g. 17:45) sends every
# recipe run SIGTERM at that time, so it stops after a checkpoint. Started again, the script resumes each
# unfinished recipe run of $RUNS_DIR from its newest checkpoint (`resume=`), and releases the
# claims of runs no process runs any more. Give such lines checkpoint.include_replay_buffer=true,
# so the resumed run samples from the data it had.
#
# `run_queue.sh --count-training` prints how many training processes run on the machine now.
set -u
cd "$(dirname "$0")/../.."
# Training processes on the machine, whoever started them (the python processes only: a run under
# STOP_AT has a `timeout` parent with the same arguments).
training_processes() { pgrep -fc '^([^ ]*/)?python[0-9.]* (recipes/train|benchmarks/plain_sac)\.py '; }
if [ "${1:-}" = --count-training ]; then training_processes; exit 0; fi
RUNS_DIR=$(realpath -m "${RUNS_DIR:-runs/sample_efficiency}")
QUEUE=$(realpath "${QUEUE:-benchmarks/sample_efficiency/queue.txt}")
JOBS=${JOBS:-2}
mkdir -p "$RUNS_DIR"
for claim in "$RUNS_DIR"/*.claim; do   # claims of an earlier invocation whose run has stopped
  [ -d "$claim" ] || continue
  pgrep -f "$RUNS_DIR/$(basename "$claim" .claim)( |/|\$)" >/dev/null || rmdir "$claim"
done
stop_in() {   # the `timeout` prefix that stops a run at STOP_AT (nothing without it)
  [ -n "${STOP_AT:-}" ] || return 0
  left=$(( $(date -d "$STOP_AT" +%s) - $(date +%s) ))
  echo "timeout -s TERM -k 300 $(( left > 1 ? left : 1 ))"
}
worker() {
  while true; do
    picked=""
    while read -r name kind args; do
      [ -z "$name" ] || [[ $name == \#* ]] && continue
      [ -f "benchmarks/sample_efficiency/runs/$name/DONE" ] && continue   # committed and finished
      [ -f "$RUNS_DIR/$name/DONE" ] && continue                              # finished here
      mkdir "$RUNS_DIR/$name.claim" 2>/dev/null || continue   # atomic: one worker per run
      picked="$name"; break
    done < "$QUEUE"
    [ -z "$picked" ] && return 0
    while [ "$(training_processes)" -ge "$JOBS" ]; do   # never more than $JOBS on the machine
      sleep 20
    done
    dir=$RUNS_DIR/$picked
    if [ "$kind" = recipe ] && compgen -G "$dir/checkpoints/checkpoint-*" >/dev/null; then
      # An unfinished run of an earlier invocation: continue it (its logs stay in $dir).
      $(stop_in) python recipes/train.py resume="$dir/checkpoints" progress_bar=false \
        hydra.run.dir="$dir.resumed" >>"$RUNS_DIR/$picked.log" 2>&1 && touch "$dir/DONE"
      continue
    fi
    rm -rf "$dir"
    if [ "$kind" = plain ]; then
      python benchmarks/plain_sac.py $args --out "$dir" >"$RUNS_DIR/$picked.log" 2>&1 && touch "$dir/DONE"
    else
      $(stop_in) python recipes/train.py eval.every_frames=5000 $args progress_bar=false hydra.run.dir="$dir" \
        >"$RUNS_DIR/$picked.log" 2>&1 && touch "$dir/DONE"
    fi
  done
}
for _ in $(seq "$JOBS"); do worker & done
wait
