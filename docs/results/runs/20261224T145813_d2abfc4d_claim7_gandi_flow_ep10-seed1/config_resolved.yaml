domain:
  name: bin_packing
  context_shape:
  - 2
  train_epochs: 500
  budget:
    seconds: null
    max_samples: 2000
    max_expansions: null
    max_checks: null
  width: 0.55
  depth: 0.3
  n_obj_choices:
  - 5
  - 6
  - 7
  - 8
  size_min:
  - 0.105
  - 0.1
  - 0.09
  - 0.08
  size_max:
  - 0.12
  - 0.11
  - 0.1
  - 0.09
  context: omega
  context_shapes:
    omega:
    - 2
    state:
    - 26
  ik: analytic
  reconsider_penalty: 0.5
model:
  name: gandi
  prefilter: false
  prefilter_draws: 8
  importance:
    lr: 1.0
    max_epochs: 5000
    batches_per_epoch: 1
    val_fraction: 0.2
    patience: 200
    alpha: 0.0
    clip_quantile: null
    min_ess_share: 0.05
    context: all
    normalise: null
    node_cap: null
  feasibility: false
  feasibility_power: 1.0
  feasibility_candidates: 8
  family: flow
  replay_jitter: 0.05
  replay_neighbours: 30
  flow_transforms: 3
  flow_hidden:
  - 64
  - 64
  flow_val_fraction: 0.2
  flow_patience: 50
arch:
  kind: dense
  noise_dim: 4
  d_hidden:
  - 64
  - 64
  g_hidden:
  - 64
  - 64
  w_hidden:
  - 64
  - 64
  activation: relu
  d_activation: leaky_relu
  conv_filters: 256
  init: torch
optim:
  name: stable
  d_lr: 0.0002
  g_lr: 0.0002
  betas:
  - 0.5
  - 0.999
  ema_decay: 0.999
planner:
  policy: dfs
  k: 3
  reconsider: true
  reconsider_penalty: 0.5
  budget:
    seconds: null
    max_samples: 2000
    max_expansions: null
    max_checks: null
    clock: cpu
train:
  episodes: 10
  batch_size: 32
  max_epochs: 500
  max_steps: null
  checkpoint_every: 10
  last_every_seconds: 10.0
  progress_every_seconds: 5.0
  figure_every: 10
  histograms: true
  histogram_every: 10
  seeds: null
eval:
  repetitions: 100
  planner_seeds: 3
  seed_start: 8100000
  select_every: 10
  select_trials: 10
  select_seed_start: 2000000
  select_by: nll
  time_limit: null
  sampler_buffer: 256
  sampler_lookahead: 0
  workers: 1
  compare_uniform: true
  uniform_mix: 0.0
  progress_every_seconds: 5.0
  n_samples: 2000
  mmd_bandwidth: 0.2
  ratio_points: 5000
collect:
  cache_dir: outputs/cache
  seed_start: 1600000
  seed_stride: 10000
  shared_across_seeds: false
  max_searches: 10000
  cache_instances: true
  progress_every_seconds: 5.0
diagnose:
  instances: 20
  seed_start: 8100000
  budgets: null
  draws_per_state: 30
  classify_per_state: 8
  max_depth: 10
  solver_samples: 1000
  checkpoint: null
seed: 1
device: cpu
threads: 1
overwrite: false
rule_commit: d2abfc4d4e964cd8b2f58b82d5fbb4ad6ab5f28c
stage: all
