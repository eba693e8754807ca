# The paper's stow task: 8 objects of 0.07 m into three shelf bins that already hold 10
# obstacles of 0.05 m; the Panda stands on a mobile base whose (x, y) is part of the action.
name: stow
context: omega           # what learned samplers condition on: omega = the obstacles' (x, y) (the paper's),
                         #   or state = rows (x, y, kind) of the obstacles, then the objects placed so far
context_shapes:          # the context's shape per choice: matrices, rows for arch=conv (tasks/stow.py)
  omega: [10, 2]
  state: [18, 3]         # 10 obstacles + 8 object slots
context_shape: ${oc.select:.context_shapes.${.context},null}  # follows domain.context (checked against the domain)
train_epochs: 500        # GAN epochs by default here: the paper's cap
budget:                  # planner.budget.* overrides
  seconds: null          # the paper's protocol: 30 s (machine-dependent)
  max_samples: 600       # calibrated: the uniform sampler solves 21% of the held-out instances (README)
  max_expansions: null
