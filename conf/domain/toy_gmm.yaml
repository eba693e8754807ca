# The paper's illustrative example: p = 2 Gaussians, q = 3 Gaussians with larger variances.
defaults:
  - /schema/domain@_here_: toy_gmm   # the types of this group's keys (gandi/config/schema.py)
  - _self_

name: toy_gmm
n_p: 30            # on-target samples (from p)
n_q: 2000          # off-target samples (from q)
p:
  means: [[1.0, 1.0], [3.0, 1.0]]
  stds: [0.2, 0.2]   # isotropic; or give full matrices in covs
  covs: null
  weights: [0.5, 0.5]
q:
  means: [[1.0, 1.0], [3.0, 1.0], [2.0, 2.0]]
  stds: [0.4, 0.4, 0.4]
  covs: null
  weights: [1.0, 1.0, 1.0]
action_low: [-0.5, -0.5]
action_high: [4.5, 3.5]
context_shape: [0]   # no context
