# @package _global_
# Default: converged reliably in a probe on the toy (docs/usage.md, "Optimiser presets").
# The preset also picks the discriminator's activation, an architecture value: arch.d_activation.
optim:
  name: stable
  d_lr: 2.0e-4
  g_lr: 2.0e-4
  betas: [0.5, 0.999]
  ema_decay: 0.999     # EMA of G's weights; the EMA generator is checkpointed and sampled
arch:
  d_activation: leaky_relu
