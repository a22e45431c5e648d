# LazyMemmapStorage: memory-mapped files in <run folder>/replay_buffer.
defaults:
  - tensor
  - _self_
storage: lazy_memmap
