# GANDI's LSIF importance ratio as a per-row weight in D's loss on the pool Dp u Dq (no bootstrap).
defaults:
  - /schema/model@_here_: weighted   # the types of this group's keys (gandi/config/schema.py)
  - keys/generator_feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: gan_weighted
importance:
  lr: 1.0                # Adadelta, as in the paper's appendix
  max_epochs: 5000
  batches_per_epoch: 1   # 1 = full batch
  val_fraction: 0.2      # held-out share of Dp and of Dq for early stopping on LSIF
  patience: 200          # epochs without held-out improvement before stopping
  alpha: 0.0             # RuLSIF: the ratio p / (alpha p + (1 - alpha) q), bounded by 1/alpha; 0 = the paper's p/q
  clip_quantile: null    # cap w_hat at this quantile of its pool values before weighting; null = no cap
  min_ess_share: 0.05    # warn when w_hat's effective sample size is below this share of the pool
  context: all           # what w_hat conditions on: the sampler's context (all) or the episode's omega only (omega)
  normalise: null        # null: the joint ratio (the paper's); node: over its mean at each node, the conditional ratio
  node_cap: null         # with normalise=node: a node's weights keep mean min(their mean, node_cap) instead of 1
