# Standard GAN on the on-target actions only.
name: gan
