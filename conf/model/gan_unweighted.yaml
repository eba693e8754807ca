# Ablation: GAN on the pooled on- and off-target actions, no importance weights.
defaults:
  - /schema/model@_here_: plain   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: gan_unweighted
