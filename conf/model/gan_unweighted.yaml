# Ablation: GAN on the pooled on- and off-target actions, no importance weights.
defaults:
  - /schema/model@_here_: generator   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: gan_unweighted
feasibility: false       # true: weigh generated candidates by P_hat(feasible), as model=gan's (conf/model/gan.yaml)
feasibility_power: 1.0
feasibility_candidates: 8
