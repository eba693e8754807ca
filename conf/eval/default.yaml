n_samples: 2000       # generated samples (and fresh p samples) for the toy's metrics
mmd_bandwidth: 0.2    # Gaussian-kernel bandwidth of distance_to_p (p's std by default)
ratio_points: 5000    # fresh q points for w_error
# planning domains
repetitions: 100          # held-out instances in the final evaluation
planner_seeds: null       # searches of each of them, each with its own planner stream, for the sampler and uniform alike (null: 1)
seed_start: 1000000       # their seeds start here (disjoint from training and selection)
select_every: 10          # test every N-th epoch's weights (the paper: every epoch); null = last only
select_trials: 10         # selection instances per tested epoch (the paper: 10)
select_seed_start: 2000000
select_by: ${selection_of:${oc.select:model.family,gan}}  # trials: the paper's selection searches; nll: the lowest
                          #   held-out NLL, no searches; by default nll for a flow (model.family=flow), else trials
time_limit: null          # seconds per search (the paper: 5); null = the planner's count budget
sampler_buffer: ${oc.select:domain.sampler_buffer,256}  # learned actions generated per context at once
sampler_lookahead: ${oc.select:domain.sampler_lookahead,0}  # queued nodes sampled in the same network call
workers: 1                # processes for selection and evaluation, each with its own pybullet world
compare_uniform: true     # also plan each instance and planner stream with the uniform sampler, the two back to back
uniform_mix: 0.0          # each action of a learned sampler drawn by the uninformed one with this probability (0: the paper's)
