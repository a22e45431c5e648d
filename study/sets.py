"""Every result set of the study: where its raw run folders are in the history and the results-tool
flags that turn them into the set's table and figures.

``folders`` are paths inside ``RAW_COMMIT``, the last commit that holds the raw run folders
(``.hydra/`` config and TensorBoard events); a set without folders was made from a CSV alone.
``labels`` (``--group-by``/``--env-by``) only matter when reading folders: a CSV keeps its labels.
"""
from __future__ import annotations

RAW_COMMIT = "e7bda583048dcf0f881b47722267a7d1472346a7"
REFERENCE = "study/analysis/reference/sac_simbav2_mujoco.csv"  # the published SAC curve, drawn on plots

P = "benchmarks/sample_efficiency/runs"  # population=5 runs (one folder, members/seed<N> inside)
R = "benchmarks/results/runs"  # single runs
REF = ["--reference", REFERENCE]
PANDA = [f"{P}/panda{reward}_{loss}_pop5" for reward in ("dense", "sparse") for loss in ("sac", "csac_paper", "csac")]
MAIN_ARMS = [f"{P}/{task}_{loss}_qlr1e-3_pop5" for task in ("hc", "hopper") for loss in ("sac", "csac")]


def _single(names: str) -> list[str]:
    return [f"{R}/{name}" for name in names.split()]


def _seeds(prefix: str, seeds) -> list[str]:
    return [f"{R}/{prefix}_seed{s}" for s in seeds]


SETS: dict[str, dict] = {
    "main": dict(
        folders=MAIN_ARMS,
        args=["--last-k", "3", "--baseline", "sac", "--reach", "HalfCheetah-v4=4000", "--reach", "Hopper-v4=1000",
              *REF],
    ),
    "variants": dict(
        folders=[f"{P}/{task}_{arm}_pop5" for task in ("hc", "hopper")
                 for arm in ("sac_qlr1e-3", "sac_alpha0.2", "sac_alpha0.7", "csac_paper", "csac_qlr1e-3")],
        labels=["--group-by", "loss.fixed_alpha", "--group-by", "loss.alpha_init"],
        args=["--last-k", "3", "--baseline", "sac (fixed_alpha=False, alpha_init=0.01)",
              "--reach", "HalfCheetah-v4=4000", "--reach", "Hopper-v4=1000", *REF],
    ),
    "n_steps": dict(
        folders=[f"{P}/hc_{arm}_pop5" for arm in ("sac_qlr1e-3", "csac_qlr1e-3", "sac_nstep3", "csac_nstep3")],
        labels=["--group-by", "loss.n_steps"],
        args=["--last-k", "3", "--baseline", "sac (n_steps=1)", "--baseline", "csac (n_steps=1)",
              "--max-frames", "90000", "--reach", "HalfCheetah-v4=4000", *REF],
    ),
    "ere": dict(
        folders=[f"{P}/hc_{arm}_pop5" for arm in ("sac_qlr1e-3", "csac_qlr1e-3", "sac_ere", "csac_ere")],
        labels=["--group-by", "replay_buffer.emphasize_recent"],
        args=["--last-k", "3", "--baseline", "sac (emphasize_recent=False)", "--baseline",
              "csac (emphasize_recent=False)", "--reach", "HalfCheetah-v4=4000", *REF],
    ),
    "meta": dict(
        folders=[f"{P}/hc_{arm}_pop5" for arm in ("sac_qlr1e-3", "csac_qlr1e-3", "sac_meta", "csac_meta")],
        labels=["--group-by", "loss.alpha_tuning"],
        args=["--last-k", "3", "--baseline", "sac (alpha_tuning=target_entropy)", "--baseline",
              "csac (alpha_tuning=target_entropy)", "--max-frames", "60000", "--reach", "HalfCheetah-v4=4000", *REF],
    ),
    "robots": dict(
        folders=PANDA,
        labels=["--env-by", "env.dense"],
        args=["--metric", "eval/success_rate", "--last-k", "3", "--baseline", "sac",
              "--reach", "PandaReach-v3 (dense=True)=0.9", "--reach", "PandaReach-v3 (dense=False)=0.9"],
    ),
    "robots_return": dict(
        folders=PANDA,
        labels=["--env-by", "env.dense"],
        args=["--last-k", "3", "--baseline", "sac"],
    ),
    "walker_ant": dict(
        folders=[f"{P}/{task}_{loss}_pop5" for task in ("walker", "ant") for loss in ("sac", "csac_paper", "csac")],
        args=["--last-k", "3", "--baseline", "sac", "--reach", "Walker2d-v4=500", "--reach", "Ant-v4=500", *REF],
    ),
    "tune": dict(
        folders=[f"{P}/{task}_{arm}_tune_pop5" for task in ("hc", "hopper") for arm in ("csac", "csac_beta0.1")],
        labels=["--group-by", "loss.beta"],
        args=["--last-k", "3", "--baseline", "csac (beta=0.01)", "--reach", "HalfCheetah-v4=4000",
              "--reach", "Hopper-v4=1000", *REF],
    ),
    "tune_50k": dict(
        folders=[f"{P}/{task}_{arm}_tune_pop5" for task in ("hc", "hopper")
                 for arm in ("csac", "csac_beta0.1", "csac_tkl0.5")],
        labels=["--group-by", "loss.beta", "--group-by", "loss.target_kl"],
        args=["--max-frames", "50000", "--last-k", "1", "--baseline", "csac (beta=0.01)",
              "--reach", "HalfCheetah-v4=4000", "--reach", "Hopper-v4=1000", *REF],
    ),
    "critics_3e-4": dict(
        folders=[f"{P}/{name}_pop5" for name in ("hc_sac_g0995", "hopper_sac_g0995", "hc_csac", "hopper_csac")],
        args=["--last-k", "3", "--baseline", "sac", "--reach", "HalfCheetah-v4=4000", "--reach", "Hopper-v4=1000",
              *REF],
    ),
    "gamma": dict(
        folders=[f"{P}/{task}_sac_{arm}_pop5" for task in ("hc", "hopper") for arm in ("g0995", "a001te05")],
        labels=["--group-by", "loss.gamma"],
        args=["--last-k", "3", "--baseline", "sac (gamma=0.99)", *REF],
    ),
    "critic_lr": dict(
        folders=[f"{P}/{task}_sac_{arm}_pop5" for task in ("hc", "hopper") for arm in ("g0995", "qlr1e-3")],
        labels=["--group-by", "optim.lr_critic"],
        args=["--last-k", "3", "--baseline", "sac (lr_critic=0.0003)", *REF],
    ),
    "td3": dict(
        folders=[f"{P}/hc_td3_{arm}_50k_pop5" for arm in ("qlr1e-3", "g099_qlr3e-4")],
        labels=["--group-by", "optim.lr_critic"],
        args=["--last-k", "2", "--baseline", "td3 (lr_critic=0.0003)", "--reach", "HalfCheetah-v4=1500"],
    ),
    # Seeds 0 and 1 of old_defaults and every ablation run kept no folder: their curves are in the CSV only.
    "old_defaults": dict(
        folders=_seeds("halfcheetah_csac", (2, 3, 4)) + _seeds("halfcheetah_sac", (2, 3, 4))
        + _seeds("hopper_csac", (2, 3, 4)) + _seeds("hopper_sac", (2, 3, 4)),
        args=["--last-k", "3", "--baseline", "sac", "--reach", "HalfCheetah-v4=4000", "--reach", "Hopper-v4=600",
              *REF],
    ),
    "ablation": dict(
        folders=[],
        labels=["--group-by", "loss.prior_update", "--group-by", "loss.beta"],
        args=["--max-frames", "30000", "--last-k", "2"],
    ),
    "shift": dict(
        folders=_single("shift_halfcheetah_csac_seed0 shift_halfcheetah_sac_seed0"),
        labels=["--env-by", "env.shift.at_frames"],
        args=["--last-k", "2", "--shift-at", "25000"],
    ),
    "shift_trained": dict(
        folders=_single("shift100k_halfcheetah_csac_seed0 shift100k_halfcheetah_sac_seed0"),
        labels=["--env-by", "env.shift.at_frames"],
        args=["--last-k", "2", "--shift-at", "100000"],
    ),
    "compiled": dict(
        folders=_single("compiled_halfcheetah_csac_seed0 compiled_halfcheetah_sac_seed0"),
        labels=["--group-by", "compile.enabled"],
        args=["--last-k", "3"],
    ),
    "fork100k": dict(
        folders=[f"{R}/fork100k_{shift}{task}_{loss}_seed{s}" for shift in ("", "shift_")
                 for task in ("halfcheetah", "hopper") for loss in ("csac", "sac") for s in (2, 3, 4)],
        labels=["--env-by", "env.shift.at_frames"],
        args=["--last-k", "2", "--fork-at", "100000"],
    ),
    "beta": dict(
        folders=[f"{R}/beta_halfcheetah_csac_beta{b}_seed{s}" for b in ("0.001", "0.1") for s in (2, 3, 4)]
        + _seeds("beta_hopper_csac_beta0.1", range(5))
        + [f"{R}/{task}_{loss}_seed{s}" for task in ("halfcheetah", "hopper") for loss in ("csac", "sac")
           for s in (2, 3, 4)],
        labels=["--group-by", "loss.beta"],
        args=["--last-k", "3"],
    ),
    # A Hydra sweep and a pipeline check whose folders were never committed.
    "cartpole": dict(folders=[], args=["--last-k", "3"]),
    "pilot": dict(folders=[], args=["--last-k", "1"]),
}
