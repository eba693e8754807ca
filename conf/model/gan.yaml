# Standard GAN on the on-target actions only.
defaults:
  - /schema/model@_here_: generator   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: gan
feasibility: false       # true: each action is one of feasibility_candidates generated ones, drawn by
                         #   P_hat(feasible) ** feasibility_power, P_hat a classifier fit on every draw of the
                         #   experience's searches (gandi/learn/generators/weighted_draws.py; checkpoints/feasibility.pt)
feasibility_power: 1.0   # the exponent of P_hat
feasibility_candidates: 8  # M: generated candidates per returned action
# model.family: gan (the paper's; default) | replay (the targets themselves, drawn at a context's
#   model.replay_neighbours nearest rows with jitter model.replay_jitter; nothing trained) | flow
#   (a conditional normalizing flow, weighted maximum likelihood); see gandi/learn/options.py FamilySettings
