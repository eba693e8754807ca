# @package _global_
# The paper's stow sweep: every model at 10, 20, 35 and 50 training episodes with the
# appendix's conv networks on the obstacle poses; selection and evaluation as for bin packing.
#   python -m gandi.main experiment=paper_stow [eval.time_limit=30] [hydra/launcher=joblib hydra.launcher.n_jobs=2]
defaults:
  - override /domain: stow
  - override /planner: dfs
  - override /arch: conv
  - override /train: paper
  - override /optim: stable

eval:
  select_every: 10
  compare_uniform: false
train:
  checkpoint_every: 10
  histograms: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/multirun/paper_stow/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${model.name}_ep${train.episodes}_seed${seed}
  sweeper:
    params:
      model: uniform,gan,gan_unweighted,gandi
      train.episodes: 10,20,35,50
