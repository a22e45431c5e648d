# TorchRL TensorboardLogger, events in <run folder>/tb/<exp_name>.
backend: tensorboard          # tensorboard | csv | none
subdir: tb
exp_name: ${loss.name}_${env.task}-${env.version}_seed${seed}
every_frames: 1000
