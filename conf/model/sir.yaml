# SIR: the domain's uninformed sampler, resampled by GANDI's importance ratio (gandi/learn/ratio/resampling.py).
# At a node, M = candidates uninformed actions per requested one are scored by w_hat(state, action)
# in one net call, and k are kept, drawn without replacement by weight. No GAN is trained, so
# there are no epochs to select: the run plans with checkpoints/sir.pt.
defaults:
  - /schema/model@_here_: sir   # the types of this group's keys (gandi/config/schema.py)
  - keys/feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: sir
importance:
  lr: 1.0                # Adadelta, as GANDI's
  max_epochs: 5000
  batches_per_epoch: 1   # 1 = full batch
  val_fraction: 0.2      # held-out share of Dp and of Dq for early stopping on the (Ru)LSIF objective
  patience: 200          # epochs without held-out improvement before stopping
  alpha: 0.1             # RuLSIF: the ratio p / (alpha p + (1 - alpha) q), bounded by 1/alpha (the probe's best)
  clip_quantile: null    # not used for resampling: the bound is alpha's
  min_ess_share: 0.05    # warn when w_hat's effective sample size on the pool is below this share
  context: all           # the sampler's context, which domain_context makes the search state
candidates: 8            # M: uninformed candidates per returned action
temperature: 1.0         # tau: keep candidates with probability proportional to w_hat ** (1 / tau)
select: sample           # sample: k drawn without replacement by weight; top: the k highest
generator: null          # the candidates' source: null = the domain's uninformed sampler; a trained generator's
                         #   checkpoints/epoch_XXX.pt (same domain and context) = that GAN's draws
domain_context: state    # the domain.context this model asks for (bin packing, stow; reconfiguration's is the state)
staged: true             # stow: score placements, search bases for the chosen only (its sampler is staged)
expansions_per_call: null  # a node's next expansions scored in one net call; null: the mean expansions per node
                         #   so far, at most 8 (a backtracking DFS re-expands its nodes, a BFS rarely)
target_ess: null         # set tau at fit time so the ratio's mean effective share of a node's candidates is this
                         #   (gandi/learn/ratio/sharpness.py); null: tau is temperature
score_choice: false      # true: score the whole action, its discrete choice included (reconfiguration: which obstacle
                         #   moves), by the domain's relational view of it or the choice one-hot (gandi/plan/views.py)
