"""The classifiers beside a sampler: the feasibility model P_hat and stow's base reach."""
