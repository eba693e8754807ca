# The paper's bin packing task in a narrower bin: 5-8 identical square objects into a 0.55 m x 0.3 m
# shelf bin, side grasps from the open front with a fixed Franka Panda (tasks/bin_packing.py has
# the layout). bin_packing_wide.yaml is the paper's 1 m wide region with smaller objects.
defaults:
  - /schema/domain@_here_: bin_packing   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: bin_packing
width: 0.55                           # placement region along x [m]: x in [-width/2, width/2]
depth: 0.3                            # placement region along y [m], from the open front
n_obj_choices: [5, 6, 7, 8]           # drawn uniformly per instance
size_min: [0.105, 0.10, 0.09, 0.08]   # per n_obj: size ~ U[size_min, size_max] [m], redrawn until
size_max: [0.12, 0.11, 0.10, 0.09]    #   greedy packing places all n_obj (solvable)
train_epochs: 500    # GAN epochs by default here: the paper's cap (train.max_epochs overrides)
context: ${oc.select:model.domain_context,omega}  # omega unless the model asks (sir: state)
                     #   what learned samplers condition on: omega = [n_obj, size] (the paper's), or
                     #   state = omega + each object slot's (x, y, placed) so far (tasks/bin_packing.py)
context_shapes:      # the context's shape per choice; state: 2 + 3 x max(n_obj_choices) (dense arch)
  omega: [2]
  state: [26]
context_shape: ${oc.select:.context_shapes.${.context},null}  # follows domain.context (checked against the domain)
gandi_family: flow   # model=gandi's generator family here (model.family's default): the flow, which the final range
                     #   found ahead of the paper's GAN (docs/final.md, round 2 claim 8); experiment=paper_* keep gan
ik: analytic         # how the arm checks solve IK: analytic = panda_py's closed form (joint 7 free), pybullet =
                     #   one round of pybullet's IK per seed-table seed (tasks/side_grasp.py; docs/history.md)
# Calibrated on uniform-sampler diagnostics only (python -m gandi.diagnose, 100 held-out
# instances; docs/results/bin_packing.md), before any learned sampler was trained on it.
reconsider_penalty: 0.5  # planner=dfs: depth levels a node loses per earlier expansion
budget:              # the planner's default budget for this domain (planner.budget.* overrides)
  seconds: null      # the paper's protocol: 5 s (machine-dependent)
  max_samples: 2000  # calibrated on the uniform sampler (docs/results/bin_packing.md)
  max_expansions: null
