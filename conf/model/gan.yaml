# Standard GAN on the on-target actions only.
defaults:
  - /schema/model@_here_: generator   # the types of this group's keys (gandi/config/schema.py)
  - keys/generator_feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: gan
# model.family: gan (the paper's; default) | replay (the targets themselves, drawn at a context's
#   model.replay_neighbours nearest rows with jitter model.replay_jitter; nothing trained) | flow
#   (a conditional normalizing flow, weighted maximum likelihood); see gandi/learn/options.py FamilySettings
