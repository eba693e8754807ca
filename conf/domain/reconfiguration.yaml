# The paper's reconfiguration task: a fixed Franka Panda moves five 0.05 m obstacles inside a
# 0.7 m x 0.4 m shelf bin until a side grasp of the 0.07 m target at the back is collision-free
# (tasks/reconfiguration.py has the layout). Action = [obstacle, x, y]: the obstacle is drawn
# uniformly by every sampler, the learned samplers generate the placement (x, y).
defaults:
  - /schema/domain@_here_: reconfiguration   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: reconfiguration
min_blockers: 2          # instances start with at least this many obstacles blocking the target
context_shape: [6, 2]    # the poses of the 5 obstacles (in index order) and the target: arch=conv
ik: analytic             # how the arm checks solve IK: analytic = panda_py's closed form (joint 7 free), pybullet =
                         #   one round of pybullet's IK per seed-table seed (tasks/side_grasp.py; docs/history.md)
train_epochs: 500        # GAN epochs by default here: the paper's cap
sampler_buffer: 12       # contexts change per node: small buffers per context ...
sampler_lookahead: 64    # ... filled for the next 64 queued nodes in one network call
budget:                  # planner.budget.* overrides (use planner=bfs, the paper's planner here)
  seconds: null          # the paper's protocol: 10 s (machine-dependent)
  max_samples: 400       # calibrated against the uniform sampler with BFS, k = 3 (see the module)
  max_expansions: null
