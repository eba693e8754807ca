# GANDI: LSIF importance ratio, bootstrap of the pool with p ~ w_hat, GAN on the result.
name: gandi
importance:
  lr: 1.0                # Adadelta, as in the paper's appendix
  max_epochs: 5000
  batches_per_epoch: 1   # 1 = full batch
  val_fraction: 0.2      # held-out share of Dp and of Dq for early stopping on LSIF
  patience: 200          # epochs without held-out improvement before stopping
