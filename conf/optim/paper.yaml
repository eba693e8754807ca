# @package _global_
# The paper's appendix: Adam lr 1e-3 for D and G (Keras defaults otherwise), ReLU, no EMA.
# The preset also picks the discriminator's activation, an architecture value: arch.d_activation.
optim:
  name: paper
  d_lr: 1.0e-3
  g_lr: 1.0e-3
  betas: [0.9, 0.999]
  ema_decay: null
arch:
  d_activation: relu
