# Uniform over the action box: the planner's default sampler, no training.
name: uniform
