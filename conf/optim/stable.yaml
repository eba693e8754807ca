# Default: converged reliably in a probe on the toy (see README "Optimiser presets").
name: stable
d_lr: 2.0e-4
g_lr: 2.0e-4
betas: [0.5, 0.999]
d_activation: leaky_relu
ema_decay: 0.999     # EMA of G's weights; the EMA generator is checkpointed and sampled
