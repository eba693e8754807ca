# gandi: compose with domain=, model=, arch=, optim=, train=, eval= (see README).
defaults:
  - domain: toy_gmm
  - model: gandi
  - arch: dense
  - optim: stable
  - train: default
  - eval: default
  - _self_

seed: 0
device: cpu        # or cuda / cuda:N
threads: 1         # torch intra-op threads; the nets are tiny, a second thread does not help
overwrite: false   # refuse to replace an existing results.json unless true

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${domain.name}_${model.name}_seed${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${domain.name}_${model.name}_seed${seed}
  job:
    chdir: false
