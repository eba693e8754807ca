# @package _global_
# The paper's stow sweep: every model at 10, 20, 35 and 50 training episodes with the
# appendix's conv stacks on the obstacle poses, at most 500 epochs, the best of every 50th
# epoch's weights (10 selection trials each) evaluated on 100 held-out instances.
# The conv stacks come with Glorot-uniform initialisation (Keras's default, which the paper
# used) and 32 noise inputs (conf/arch/conv.yaml; the paper does not say): with PyTorch's
# default init and 4 noise inputs the conv GAN does not train on this data (README). One
# choice for this machine: a selection stride of 50 epochs (the paper tests every epoch; a
# uniform stow trial costs ~5 s at the 1800-sample budget).
#   python -m gandi.main experiment=paper_stow [eval.time_limit=30] [hydra/launcher=joblib hydra.launcher.n_jobs=2]
# Then: python -m gandi.report <sweep dir>
defaults:
  - override /domain: stow
  - override /planner: dfs
  - override /arch: conv
  - override /train: paper
  - override /optim: stable

eval:
  select_every: 50
  compare_uniform: false   # the uniform sampler is a job of the sweep
train:
  histograms: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/multirun/paper_stow/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${model.name}_ep${train.episodes}_${seed_label:${seed},${train.seeds}}
  sweeper:
    params:
      model: uniform,gan,gan_unweighted,gandi
      train.episodes: 10,20,35,50
