# @package _global_
# The paper's bin packing sweep (its success-rate figure): every model at 10, 20, 35 and 50
# training episodes, at most 500 epochs, every 10th epoch's weights tested on 10 selection
# trials, the best evaluated on 100 held-out instances. Then: python -m gandi.report <sweep dir>
#   python -m gandi.main experiment=paper_bin_packing [hydra/launcher=joblib hydra.launcher.n_jobs=2]
defaults:
  - override /domain: bin_packing
  - override /planner: dfs
  - override /train: paper
  - override /optim: stable

domain:
  gandi_family: gan        # the paper's GANDI trains a GAN (the domain's own default is the flow)
eval:
  select_every: 10
  compare_uniform: false   # the uniform sampler is a job of the sweep
train:
  histograms: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/multirun/paper_bin_packing/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${model.name}_ep${train.episodes}_${seed_label:${seed},${train.seeds}}
  sweeper:
    params:  # the largest counts first, each count's models together: the two workers finish
             # together, and a uniform job does not wait on another's evaluation (shared_results)
      train.episodes: 50,35,20,10
      model: uniform,gan,gan_unweighted,gandi
