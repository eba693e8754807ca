# The paper's bin packing task with its 1 m x 0.3 m placement region: 5-8 identical square
# objects, sizes from 0.05 m, side grasps from the open front with a fixed Franka Panda
# (tasks/bin_packing.py has the layout; BinPacking.wide() is this config). The same domain
# code as bin_packing.yaml (the name is what the code dispatches on), only wider and with
# smaller objects. Use it with domain=bin_packing_wide.
defaults:
  - /schema/domain@_here_: bin_packing_wide   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: bin_packing
width: 1.0                            # placement region along x [m]: x in [-width/2, width/2]
depth: 0.3                            # placement region along y [m], from the open front
n_obj_choices: [5, 6, 7, 8]           # drawn uniformly per instance
size_min: [0.05, 0.05, 0.05, 0.05]    # per n_obj: size ~ U[size_min, size_max] [m], redrawn until
size_max: [0.11, 0.10, 0.09, 0.08]    #   greedy packing places all n_obj (solvable)
train_epochs: 500    # GAN epochs by default here: the paper's cap (train.max_epochs overrides)
context: ${oc.select:model.domain_context,omega}  # omega unless the model asks (sir: state)
                     #   what learned samplers condition on: omega = [n_obj, size] (the paper's), or
                     #   state = omega + each object slot's (x, y, placed) so far (tasks/bin_packing.py)
context_shapes:      # the context's shape per choice; state: 2 + 3 x max(n_obj_choices) (dense arch)
  omega: [2]
  state: [26]
context_shape: ${oc.select:.context_shapes.${.context},null}  # follows domain.context (checked against the domain)
ik: analytic         # how the arm checks solve IK: analytic = panda_py's closed form (joint 7 free), pybullet =
                     #   one round of pybullet's IK per seed-table seed (tasks/side_grasp.py; docs/history.md)
budget:              # the planner's default budget for this domain (planner.budget.* overrides)
  seconds: null      # the paper's protocol: 5 s (machine-dependent)
  max_samples: 35    # calibrated: the uniform sampler solves about half the held-out instances
  max_expansions: null
