# TorchRL CSVLogger, one file per scalar in <run folder>/csv/<exp_name>/scalars.
backend: csv
subdir: csv
exp_name: ${loss.name}_${env.task}-${env.version}_seed${seed}
every_frames: 1000
