# Baseline: conditional VAE on the on-target actions (Ichter, Harrison & Pavone, ICRA 2018).
# Encoder shaped as D (arch.d_hidden), decoder as G (arch.g_hidden, latent size arch.noise_dim);
# one Adam over both with optim.g_lr and optim.betas (no EMA). Sampling: z ~ N(0, I) -> decoder.
defaults:
  - /schema/model@_here_: cvae   # the types of this group's keys (gandi/config/schema.py)
  - keys/generator_feasibility@_here_   # the feasibility classifier's keys (conf/model/keys/)
  - _self_

name: cvae
beta: 1.0           # weight of KL(q(z | a, c) || N(0, I)) in the loss
decoder_std: 0.05   # fixed std of the Gaussian decoder in the normalised action space [-1, 1];
                    # must stay well below the data's spread (0.5**0.5, i.e. plain MSE + KL,
                    # collapses every sample onto the mean)
