"""Learning samplers from search experience: nets, the trainer, GAN, CVAE, GANDI's importance
ratio, sir, the model registry and fitting."""
