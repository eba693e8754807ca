# Ablation: GAN on the pooled on- and off-target actions, no importance weights.
name: gan_unweighted
