# @package _global_
# GAN against GANDI at an equal number of generator steps (the paper's equal-epoch protocol
# gives GANDI more updates: its bootstrapped set holds the off-target actions too).
defaults:
  - paper_bin_packing
  - _self_

train:
  max_epochs: null
  max_steps: 4000

hydra:
  sweep:
    dir: outputs/multirun/paper_bin_packing_equal_steps/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:  # the largest counts first: the two workers finish together
      train.episodes: 50,35,20,10
      model: gan,gandi
