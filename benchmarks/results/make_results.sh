#!/usr/bin/env bash
# Copies the finished runs (DONE marker) of run_queue.sh from RUNS_DIR into
# benchmarks/results/runs/ (their .hydra config and TensorBoard events only: small files), then
# regenerates the three result sets from those folders with the results tool.
set -eu
shopt -s nullglob
cd "$(dirname "$0")/../.."
RUNS_DIR=${RUNS_DIR:-runs/results}
OUT=benchmarks/results
for d in "$RUNS_DIR"/*/; do
  name=$(basename "$d")
  [ -f "$d/DONE" ] || continue
  rm -rf "$OUT/runs/$name" && mkdir -p "$OUT/runs/$name"
  cp -r "$d/.hydra" "$d/tb" "$OUT/runs/$name/"
done
R=$OUT/runs
main=($R/halfcheetah_* $R/hopper_*)
ablation=($R/ablation_* $R/halfcheetah_csac_seed0 $R/halfcheetah_sac_seed0)
shift_runs=($R/shift_*)
# CSAC vs SAC at 100k frames: final return = mean of the evaluations at 90k, 95k and 100k.
[ ${#main[@]} -gt 0 ] && python recipes/results.py "${main[@]}" --last-k 3 --out $OUT/main
# Prior schedule and beta on HalfCheetah, first 30k frames (the main seed-0 runs cut at 30k):
# final return = mean of the evaluations at 25k and 30k.
[ ${#ablation[@]} -gt 2 ] && python recipes/results.py "${ablation[@]}" --group-by loss.prior_update \
  --group-by loss.beta --max-frames 30000 --last-k 2 --out $OUT/ablation
# Friction x2.5 from 25k frames, 50k frames: final return = mean of the evaluations at 45k and 50k.
[ ${#shift_runs[@]} -gt 0 ] && python recipes/results.py "${shift_runs[@]}" --env-by env.shift.at_frames \
  --last-k 2 --out $OUT/shift
exit 0
