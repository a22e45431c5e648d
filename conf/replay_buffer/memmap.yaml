# LazyMemmapStorage: memory-mapped files in <run folder>/replay_buffer.
defaults:
  - /schema/replay_buffer/default@_here_
  - _self_
storage: lazy_memmap
