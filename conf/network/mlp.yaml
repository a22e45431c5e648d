# Actor and critic MLPs (same sizes for every loss).
defaults:
  - /schema/network/default@_here_
  - _self_
