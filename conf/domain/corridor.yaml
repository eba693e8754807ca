# The smallest planning domain (tasks/corridor.py): a corridor of 3-5 steps, actions in [0, 1],
# an action below trap_below a dead end. No pybullet; the template for a new domain.
defaults:
  - /schema/domain@_here_: corridor   # the types of this group's keys (tasks/corridor.py's CorridorKeys)
  - _self_

name: corridor
trap_below: 0.6      # the share of uniform actions that fall into the trap
context_shape: [1]   # the corridor's length
train_epochs: 100
budget:
  seconds: null
  max_samples: 30     # the uniform sampler solves about half the instances
  max_expansions: null
