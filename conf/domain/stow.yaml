# The paper's stow task: 8 objects of 0.07 m into three shelf bins that already hold 10
# obstacles of 0.05 m; the Panda stands on a mobile base whose (x, y) is part of the action.
defaults:
  - /schema/domain@_here_: stow   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: stow
context: ${oc.select:model.domain_context,omega}  # omega unless the model asks (sir: state)
                         #   what learned samplers condition on: omega = the obstacles' (x, y) (the paper's),
                         #   or state = rows (x, y, kind) of the obstacles, then the objects placed so far
n_obstacles: 10          # the paper's crowding: obstacles standing in the bins, each in a random bin ...
obstacle_size: 0.05      #   ... with a square footprint of this side [m]
n_objects: 8             # objects to stow ...
object_size: 0.07        #   ... with a square footprint of this side [m] (at most 0.08, the gripper's opening)
context_shapes:          # the context's shape per choice: matrices, rows for arch=conv (tasks/stow.py)
  omega: ['${...n_obstacles}', 2]
  state: ['${sum:${...n_obstacles},${...n_objects}}', 3]  # the obstacles, then one row per object
context_shape: ${oc.select:.context_shapes.${.context},null}  # follows domain.context (checked against the domain)
ik: analytic             # how the arm checks solve IK: analytic = panda_py's closed form (joint 7 free), pybullet =
                         #   one round of pybullet's IK per seed-table seed (tasks/side_grasp.py; docs/history.md)
uniform_placements: bins # the uniform sampler's placements: bins = uniform over the bins' usable area (the
                         #   paper's), box = over the bounding box of the three bins (docs/history.md)
base_proposal: uniform   # how sir's base search proposes bases: uniform (the paper's), or learned = uniform bases
                         #   ranked by a classifier of the experience's base tries (gandi/learn/classifiers/base_reach.py),
                         #   or learned_same_checks = only those the seed table admits, ranked, within the arm
                         #   checks of the uniform search; the uniform sampler compared with keeps uniform bases
base_frame: absolute     # how an action gives the base: absolute (x, y), the paper's, or relative = (distance,
                         #   bearing) from the placement, for learned and uniform samplers alike (tasks/stow.py)
relative_uniform: uninformed # the relative frame's uniform sampler, for collection and the paired baseline:
                         #   uninformed = a uniform base over the frame's box, paper = the paper's base search
train_epochs: 500        # GAN epochs by default here: the paper's cap
# Calibrated on uniform-sampler diagnostics only (benchmarks/budget_calibration.py and python -m
# gandi.diagnose on held-out instances; docs/results/stow.md), before any learned sampler
# was trained on it. The paper's crowding above is kept.
reconsider_penalty: 0.5  # planner=dfs: depth levels a node loses per earlier expansion
budget:                  # planner.budget.* overrides
  seconds: null          # the paper's protocol: 30 s (machine-dependent)
  max_samples: 1800      # calibrated on the uniform sampler (docs/results/stow.md)
  max_expansions: null
