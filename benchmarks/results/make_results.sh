#!/usr/bin/env bash
# Copies the finished runs (DONE marker) of run_queue.sh from RUNS_DIR into
# benchmarks/results/runs/ (their .hydra config and TensorBoard events only: small files), then
# regenerates the result sets with the results tool from those folders together with each set's
# committed curves.csv (which alone holds the runs whose folders were not kept).
#
#   SETS="tune walker_ant" bash benchmarks/results/make_results.sh   # only these sets (default: all)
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
# results.py <set> <run folders...> [options]: the set's own CSV (if any) plus the given folders.
results() {
  set_name=$1; shift
  if [ -n "${SETS:-}" ] && [[ " $SETS " != *" $set_name "* ]]; then return 0; fi
  inputs=()
  [ -f "$OUT/$set_name/curves.csv" ] && inputs+=(--from-csv "$OUT/$set_name/curves.csv")
  while [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; do inputs+=("$1"); shift; done
  [ ${#inputs[@]} -gt 0 ] || return 0
  python recipes/results.py "${inputs[@]}" "$@" --out "$OUT/$set_name"
}
# CSAC vs SAC at 100k frames on the current defaults, one population=5 run per task and algorithm
# (benchmarks/sample_efficiency/queue.txt): final return = mean of the evaluations at 90k, 95k and
# 100k; P(CSAC final > SAC final), frames to first reach 4000 (HalfCheetah) and 1000 (Hopper), the
# published SAC curve.
P=benchmarks/sample_efficiency/runs
results main $P/hc_sac_qlr1e-3_pop5 $P/hopper_sac_qlr1e-3_pop5 $P/hc_csac_qlr1e-3_pop5 $P/hopper_csac_qlr1e-3_pop5 \
  --last-k 3 --baseline sac --reach HalfCheetah-v4=4000 --reach Hopper-v4=1000 \
  --reference benchmarks/reference/sac_simbav2_mujoco.csv
# Which CSAC: SAC (auto alpha), SAC with alpha fixed at 0.2 and at 0.7, loss=csac_paper and loss=csac,
# 100k frames, one population=5 run each, on HalfCheetah and Hopper.
results variants $P/hc_sac_qlr1e-3_pop5 $P/hc_sac_alpha0.2_pop5 $P/hc_sac_alpha0.7_pop5 $P/hc_csac_paper_pop5 \
  $P/hc_csac_qlr1e-3_pop5 $P/hopper_sac_qlr1e-3_pop5 $P/hopper_sac_alpha0.2_pop5 $P/hopper_sac_alpha0.7_pop5 \
  $P/hopper_csac_paper_pop5 $P/hopper_csac_qlr1e-3_pop5 \
  --group-by loss.fixed_alpha --group-by loss.alpha_init --last-k 3 \
  --baseline "sac (fixed_alpha=False, alpha_init=0.01)" --reach HalfCheetah-v4=4000 --reach Hopper-v4=1000 \
  --reference benchmarks/reference/sac_simbav2_mujoco.csv
# SAC-family options on HalfCheetah: SAC and CSAC with the option against the same two without it
# (the main set's runs), one population=5 run each, P against both arms without it. The 3-step
# CSAC run stopped at 90k frames: every arm is cut at 90k.
results n_steps $P/hc_sac_qlr1e-3_pop5 $P/hc_csac_qlr1e-3_pop5 $P/hc_sac_nstep3_pop5 $P/hc_csac_nstep3_pop5 \
  --group-by loss.n_steps --last-k 3 --baseline "sac (n_steps=1)" --baseline "csac (n_steps=1)" --max-frames 90000 \
  --reach HalfCheetah-v4=4000 --reference benchmarks/reference/sac_simbav2_mujoco.csv
results ere $P/hc_sac_qlr1e-3_pop5 $P/hc_csac_qlr1e-3_pop5 $P/hc_sac_ere_pop5 $P/hc_csac_ere_pop5 \
  --group-by replay_buffer.emphasize_recent --last-k 3 --baseline "sac (emphasize_recent=False)" \
  --baseline "csac (emphasize_recent=False)" --reach HalfCheetah-v4=4000 --reference benchmarks/reference/sac_simbav2_mujoco.csv
# Meta-SAC: both of its runs stopped at 61k frames (about 11 min per 5k frames, against 6.5 for a plain run):
# every arm is cut at 60k.
results meta $P/hc_sac_qlr1e-3_pop5 $P/hc_csac_qlr1e-3_pop5 $P/hc_sac_meta_pop5 $P/hc_csac_meta_pop5 \
  --group-by loss.alpha_tuning --last-k 3 --baseline "sac (alpha_tuning=target_entropy)" \
  --baseline "csac (alpha_tuning=target_entropy)" --max-frames 60000 --reach HalfCheetah-v4=4000 \
  --reference benchmarks/reference/sac_simbav2_mujoco.csv
# Robot tasks: PandaReach with the dense and the sparse reward, SAC (auto alpha), loss=csac_paper and
# loss=csac, 30k frames, one population=5 run each, 10 evaluation episodes every 2k frames; final = mean
# of the evaluations at 26k, 28k and 30k. Set robots: the success rate, frames to first reach 0.9;
# set robots_return: the evaluation return.
panda=()
for reward in dense sparse; do
  for loss in sac csac_paper csac; do panda+=("$P/panda${reward}_${loss}_pop5"); done
done
results robots "${panda[@]}" --env-by env.dense --metric eval/success_rate --last-k 3 --baseline sac \
  --reach "PandaReach-v3 (dense=True)=0.9" --reach "PandaReach-v3 (dense=False)=0.9"
results robots_return "${panda[@]}" --env-by env.dense --last-k 3 --baseline sac
# Which CSAC on Walker2d-v4 and Ant-v4: SAC (auto alpha), loss=csac_paper and loss=csac, 100k frames,
# one population=5 run each; final = mean of the evaluations at 90k, 95k and 100k; frames to first
# reach 500 (a return the published SAC mean passes before 100k on both); the published SAC curve.
results walker_ant $P/{walker,ant}_{sac,csac_paper,csac}_pop5 --last-k 3 --baseline sac --reach Walker2d-v4=500 --reach Ant-v4=500 \
  --reference benchmarks/reference/sac_simbav2_mujoco.csv
# Tuning the default CSAC on other seeds (5-9) than the reported ones: beta = 0.01 (the default)
# against 0.1, HalfCheetah-v4 and Hopper-v4, 100k frames, one population=5 run each; final = mean of
# the evaluations at 90k, 95k and 100k.
results tune $P/{hc,hopper}_{csac,csac_beta0.1}_tune_pop5 --group-by loss.beta --last-k 3 --baseline "csac (beta=0.01)" \
  --reach HalfCheetah-v4=4000 --reach Hopper-v4=1000 --reference benchmarks/reference/sac_simbav2_mujoco.csv
# The same seeds at 50k frames, with a third arm: beta adapting towards a KL of 0.5 nats
# (loss.target_kl=0.5), whose runs stopped at 50k; every arm is cut at 50k and scored by its
# evaluation there.
results tune_50k $P/{hc,hopper}_{csac,csac_beta0.1,csac_tkl0.5}_tune_pop5 --group-by loss.beta --group-by loss.target_kl \
  --max-frames 50000 --last-k 1 --baseline "csac (beta=0.01)" --reach HalfCheetah-v4=4000 --reach Hopper-v4=1000 \
  --reference benchmarks/reference/sac_simbav2_mujoco.csv
# The same with the critics at the previous learning rate (optim.lr_critic=3e-4).
results critics_3e-4 $P/hc_sac_g0995_pop5 $P/hopper_sac_g0995_pop5 $P/hc_csac_pop5 $P/hopper_csac_pop5 --last-k 3 \
  --baseline sac --reach HalfCheetah-v4=4000 --reach Hopper-v4=1000 --reference benchmarks/reference/sac_simbav2_mujoco.csv
# The same on the old defaults (gamma 0.99, alpha from 1.0 towards -dim(A)), single runs:
# frames to first reach 4000 (HalfCheetah) and 600 (Hopper).
results old_defaults $R/halfcheetah_* $R/hopper_* --last-k 3 --baseline sac --reach HalfCheetah-v4=4000 \
  --reach Hopper-v4=600 --reference benchmarks/reference/sac_simbav2_mujoco.csv
# Prior schedule and beta on HalfCheetah, first 30k frames (the old_defaults seed-0 runs cut at 30k):
# final return = mean of the evaluations at 25k and 30k.
results ablation $R/ablation_* $R/halfcheetah_*_seed0 --group-by loss.prior_update --group-by loss.beta \
  --max-frames 30000 --last-k 2
# Friction x2.5 from 25k frames, 50k frames: final return = mean of the evaluations at 45k and 50k;
# recovery.md: the dip after the shift and the frames to get back to 95 % of the return before.
results shift $R/shift_* --env-by env.shift.at_frames --last-k 2 --shift-at 25000
# Friction x2.5 from 100k frames on a trained policy, 150k frames: final return = mean of the
# evaluations at 145k and 150k.
results shift_trained $R/shift100k_* --env-by env.shift.at_frames --last-k 2 --shift-at 100000
# The compiled update (compile.enabled=true), seed 0, 100k frames: final = mean at 90k, 95k, 100k.
results compiled $R/compiled_* --group-by compile.enabled --last-k 3
# Trained policies (100k frames, seeds 2-4) forked at 100k onto a fresh replay buffer, 50k frames
# more, with friction x2.5 from the fork on and without (control): final = mean at 145k and 150k.
results fork100k $R/fork100k_* --env-by env.shift.at_frames --last-k 2 --fork-at 100000
# beta = 0.001 and 0.1 (compiled) against the old_defaults runs' beta = 0.01 and SAC (eager), seeds 2-4, 100k frames
# (beta = 0.1 on Hopper: seeds 0-4): final = mean of the evaluations at 90k, 95k and 100k.
results beta $R/beta_* $R/halfcheetah_*_seed2 $R/halfcheetah_*_seed3 $R/halfcheetah_*_seed4 \
  $R/hopper_*_seed2 $R/hopper_*_seed3 $R/hopper_*_seed4 --group-by loss.beta --last-k 3
