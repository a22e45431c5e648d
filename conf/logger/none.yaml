backend: none
subdir: logs
exp_name: run
every_frames: 1000
