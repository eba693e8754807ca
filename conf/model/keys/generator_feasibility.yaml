# The feasibility keys of the models that plan with a trained generator (the GANs, the CVAE):
# each action returned is one of feasibility_candidates generated ones, drawn by their weight
# (gandi/learn/generators/weighted_draws.py).
defaults:
  - feasibility
  - _self_

feasibility_candidates: 8  # M: generated candidates per returned action
