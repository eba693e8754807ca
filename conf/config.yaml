# gandi: compose with domain=, model=, arch=, optim=, planner=, train=, eval= (docs/usage.md).
# The default run: GANDI on bin packing, 20 training episodes, against the uniform sampler.
defaults:
  - gandi_schema     # the types of every key (gandi/config/schema.py): bad types and unknown keys are refused
  - domain: bin_packing
  - model: gandi
  - arch: dense
  - optim: stable
  - planner: dfs
  - train: default
  - eval: default
  - _self_
  - experiment: null   # experiment=<name>: a paper set-up from conf/experiment/
  - override hydra/help: gandi   # python -m gandi.main --help (conf/hydra/help/gandi.yaml)

seed: 0
device: cpu        # or cuda / cuda:N
threads: 1         # torch intra-op threads; the nets are tiny, a second thread does not help
overwrite: false   # true: replace a finished run in the run folder (checkpoints too); false: a finished run
                   #   of the same settings is skipped (a relaunched sweep resumes), of other settings refused
rule_commit: null   # the commit that wrote the rule this run is under (docs/); needed on the final range
                   #   (eval.seed_start 8,000,000+), and checked to be an ancestor of the launch commit
stage: all         # all | collect | train (planning domains: only collect search experience; or collect
                   #   and train, checkpoints and training numbers without selection or evaluation)

collect:                   # search experience with the uniform sampler (planning domains)
  cache_dir: outputs/cache # shared by runs; keyed by domain, planner and first seed
  seed_start: 0            # training instances use seeds from here on: training seed s from seed_start + s * seed_stride
  seed_stride: 10000       # each training seed's own range of instance seeds (so its own episodes)
  shared_across_seeds: false  # true: every training seed learns from the episodes of seed_start (the old convention)
  max_searches: 10000      # give up if this many searches yield too few successes
  cache_instances: true    # keep costly instances (stow) under cache_dir/instances, shared by runs
  progress_every_seconds: 5

diagnose:                  # python -m gandi.diagnose: the search regime on held-out instances
  instances: 20            # instances measured
  seed_start: ${eval.seed_start}  # their seeds (default: the final evaluation's)
  budgets: null            # count budgets for uniform_success_by_budget; null: 1/4, 1/2, 1, 2, 4 x the planner's
  draws_per_state: 30      # actions each sampler draws at a rollout state
  classify_per_state: 8    # of their feasible ones, how many are judged dead end or live
  max_depth: 10            # rollout states measured per instance, at most
  solver_samples: 1000     # budget of the backtracking search that decides a dead end
  checkpoint: null         # a learned sampler's epoch_XXX.pt: adds its anatomy beside uniform's

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${domain.name}_${model.name}_${seed_label:${seed},${train.seeds}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${domain.name}_${model.name}_${seed_label:${seed},${train.seeds}}
  job:
    chdir: false
  callbacks:
    output_folder:   # an unwritable hydra.run.dir / hydra.sweep.dir: one line, exit 2, before Hydra makes it
      _target_: gandi.run.cli.OutputFolderCheck
