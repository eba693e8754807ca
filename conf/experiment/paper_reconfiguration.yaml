# @package _global_
# The paper's reconfiguration sweep: every model at 10, 20, 35 and 50 training episodes,
# breadth-first search, the appendix's conv stacks on the poses of all objects in the bin (the
# learned sampler is called per node), at most 500 epochs, every 10th epoch's weights tested
# on 10 selection instances, the best evaluated on 100 held-out instances. Every sampler picks
# the obstacle to move uniformly; the learned ones generate its placement.
# One choice for this machine: 64 conv filters instead of the appendix's 256. Every node has
# its own context, so no encoding is shared and a 256-filter GAN step costs several times a
# 64-filter one (docs/results/reconfiguration.md; arch.conv_filters=256 restores them).
#   python -m gandi.main experiment=paper_reconfiguration [eval.time_limit=10] [hydra/launcher=joblib hydra.launcher.n_jobs=2]
# Then: python -m gandi.report <sweep dir>
defaults:
  - override /domain: reconfiguration
  - override /planner: bfs
  - override /arch: conv
  - override /train: paper
  - override /optim: stable

arch:
  conv_filters: 64
eval:
  select_every: 10
  compare_uniform: false   # the uniform sampler is a job of the sweep
train:
  histograms: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/multirun/paper_reconfiguration/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${model.name}_ep${train.episodes}_${seed_label:${seed},${train.seeds}}
  sweeper:
    params:  # the largest counts first, each count's models together: the two workers finish
             # together, and a uniform job does not wait on another's evaluation (shared_results)
      train.episodes: 50,35,20,10
      model: uniform,gan,gan_unweighted,gandi
