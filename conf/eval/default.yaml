n_samples: 2000       # generated samples (and fresh p samples) for the toy's metrics
mmd_bandwidth: 0.2    # Gaussian-kernel bandwidth of distance_to_p (p's std by default)
ratio_points: 5000    # fresh q points for w_error
repetitions: 100      # planning domains: held-out instances solved per evaluation
seed_start: 1000000   # held-out instance seeds start here (disjoint from collect.seed_start)
