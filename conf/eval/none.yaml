every_frames: 0
episodes: 0
