"""The generators a model's targets train (the GAN, the CVAE, the weighted GAN, the flow,
replay), and a trained generator as a sampler."""
