# Ablation: GAN on the pooled on- and off-target actions, no importance weights.
defaults:
  - /schema/model@_here_: generator   # the types of this group's keys (gandi/config/schema.py)
  - keys/generator_feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: gan_unweighted
