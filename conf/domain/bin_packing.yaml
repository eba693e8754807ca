# The paper's bin packing task: 5-8 identical square objects into a 1 m x 0.3 m shelf bin,
# side grasps from the open front with a fixed Franka Panda (tasks/bin_packing.py has the layout).
name: bin_packing
n_obj_choices: [5, 6, 7, 8]           # drawn uniformly per instance
size_max: [0.11, 0.10, 0.09, 0.08]    # per n_obj: size ~ U[0.05, size_max], redrawn until solvable
train_epochs: 500    # GAN epochs by default here: the paper's cap (train.max_epochs overrides)
context_shape: [2]   # omega = [n_obj, size]; the learned samplers condition on it (dense arch)
budget:              # the planner's default budget for this domain (planner.budget.* overrides)
  seconds: null      # the paper's protocol: 5 s (machine-dependent)
  max_samples: 35    # calibrated: the uniform sampler solves about half the held-out instances
  max_expansions: null
