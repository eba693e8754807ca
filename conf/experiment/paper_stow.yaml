# @package _global_
# The paper's stow sweep: every model at 10, 20, 35 and 50 training episodes with the
# appendix's conv stacks on the obstacle poses, at most 500 epochs, the best of every 50th
# epoch's weights (10 selection trials each) evaluated on 100 held-out instances.
# The conv stacks come with Glorot-uniform initialisation (Keras's default, which the paper
# used) and 32 noise inputs (conf/arch/conv.yaml; the paper does not say): with PyTorch's
# default init and 4 noise inputs the conv GAN does not train on this data (docs/results/stow.md). One
# choice for this machine: a selection stride of 50 epochs (the paper tests every epoch; a
# uniform stow trial costs ~5 s at the 1800-sample budget). The appendix's 256 filters are kept,
# though conv training is most of the figure's time: with 64 (reconfiguration's machine choice)
# GANDI's generator collapses at 10 episodes in 2 of 3 seeds (training health, docs/results/stow.md).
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
    params:  # the largest counts first, each count's models together: the two workers finish
             # together, and a uniform job does not wait on another's evaluation (shared_results)
      train.episodes: 50,35,20,10
      model: uniform,gan,gan_unweighted,gandi
