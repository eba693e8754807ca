# gandi: compose with domain=, model=, arch=, optim=, planner=, train=, eval= (see README).
# The default run: GANDI on bin packing, 20 training episodes, against the uniform sampler.
defaults:
  - domain: bin_packing
  - model: gandi
  - arch: dense
  - optim: stable
  - planner: dfs
  - train: default
  - eval: default
  - _self_
  - experiment: null   # experiment=<name>: a paper set-up from conf/experiment/

seed: 0
device: cpu        # or cuda / cuda:N
threads: 1         # torch intra-op threads; the nets are tiny, a second thread does not help
overwrite: false   # refuse to replace an existing results.json unless true
stage: all         # all | collect (planning domains: only collect search experience)

collect:                   # search experience with the uniform sampler (planning domains)
  cache_dir: outputs/cache # shared by runs; keyed by domain, planner and seeds
  seed_start: 0            # training instances use seeds from here on
  max_searches: 10000      # give up if this many searches yield too few successes
  cache_instances: true    # keep costly instances (stow) under cache_dir/instances, shared by runs
  progress_every_seconds: 5

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${domain.name}_${model.name}_seed${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${domain.name}_${model.name}_seed${seed}
  job:
    chdir: false
