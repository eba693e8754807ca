# GANDI: LSIF importance ratio, bootstrap of the pool with p ~ w_hat, GAN on the result.
defaults:
  - /schema/model@_here_: weighted   # the types of this group's keys (gandi/config/schema.py)
  - keys/generator_feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: gandi
importance:
  lr: 1.0                # Adadelta, as in the paper's appendix
  max_epochs: 5000
  batches_per_epoch: 1   # 1 = full batch
  val_fraction: 0.2      # held-out share of Dp and of Dq for early stopping on LSIF
  patience: 200          # epochs without held-out improvement before stopping
  alpha: 0.0             # RuLSIF: the ratio p / (alpha p + (1 - alpha) q), bounded by 1/alpha; 0 = the paper's p/q
  clip_quantile: null    # cap w_hat at this quantile of its pool values before resampling; null = no cap
  min_ess_share: 0.05    # warn when w_hat's effective sample size is below this share of the pool
  context: all           # what w_hat conditions on: the sampler's context (all) or the episode's omega only (omega)
  normalise: null        # null: the joint ratio (the paper's); node: over its mean at each node, the conditional ratio
  node_cap: null         # with normalise=node: a node's weights keep mean min(their mean, node_cap) instead of 1
family: ${oc.select:domain.gandi_family,gan}  # the domain's choice: bin packing's is the flow (conf/domain/bin_packing.yaml)
# model.family: gan (the paper's) | replay (the targets themselves, drawn at a context's
#   model.replay_neighbours nearest rows with jitter model.replay_jitter; nothing trained) | flow
#   (a conditional normalizing flow, weighted maximum likelihood); see gandi/learn/options.py FamilySettings
