# The paper's cap: at most 500 epochs of batch 32.
defaults:
  - default
  - _self_
max_epochs: 500
