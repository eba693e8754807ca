# The appendix's conv stacks over an (objects x pose) context: conv 2x2/2x1 (256), pool 2x1,
# repeated, two conv 3x1 (256); merged with the action (D, w_hat) or noise (G).
kind: conv
noise_dim: 32        # with torch init and 4 noise inputs these stacks collapse on stow and reconfiguration (docs/results/stow.md)
d_hidden: [32, 256, 32]
g_hidden: [32, 32, 32]
w_hidden: [32, 32, 32]
activation: relu
# d_activation (the discriminator's) comes with the optim preset: relu (paper) or leaky_relu (stable)
conv_filters: 256
init: glorot         # torch | glorot (Keras's defaults, which the paper used); chosen on training health:
                     #   G's spread over the data's (results.json training.spread_share), docs/results/stow.md
