# 3 dense layers (two hidden + output) for D, G and w_hat; context flattened and concatenated.
kind: dense
noise_dim: 4
d_hidden: [64, 64]
g_hidden: [64, 64]
w_hidden: [64, 64]
activation: relu
# d_activation (the discriminator's) comes with the optim preset: relu (paper) or leaky_relu (stable)
conv_filters: 256   # unused by dense
init: torch          # torch | glorot (Keras's defaults, which the paper used)
