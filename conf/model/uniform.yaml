# Uniform over the action box: the planner's default sampler, no training.
defaults:
  - /schema/model@_here_: plain   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: uniform
