"""The importance ratio w_hat (LSIF), and sir's use of it: resampling uniform candidates by it."""
