# The paper's stow task: 8 objects of 0.07 m into three shelf bins that already hold 10
# obstacles of 0.05 m; the Panda stands on a mobile base whose (x, y) is part of the action.
name: stow
context_shape: [10, 2]   # omega = the obstacles' (x, y): arch=conv reads it as a matrix
train_epochs: 500        # GAN epochs by default here: the paper's cap
budget:                  # planner.budget.* overrides
  seconds: null          # the paper's protocol: 30 s (machine-dependent)
  max_samples: 600       # calibrated: the uniform sampler solves 21% of the held-out instances (README)
  max_expansions: null
