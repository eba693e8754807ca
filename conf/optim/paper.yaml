# The paper's appendix: Adam lr 1e-3 for D and G (Keras defaults otherwise), ReLU, no EMA.
name: paper
d_lr: 1.0e-3
g_lr: 1.0e-3
betas: [0.9, 0.999]
d_activation: relu
ema_decay: null
