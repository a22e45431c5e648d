# TensorDictReplayBuffer over a LazyTensorStorage (in memory).
storage: lazy_tensor          # lazy_tensor | lazy_memmap
size: 1_000_000
batch_size: 256
prefetch: 0                   # 0: none (prefetch was 4-5x slower on 2 cores)
prioritized: false
alpha: 0.6                    # prioritized only
beta: 0.4
