# python -m gandi.main --help: gandi's own page (Hydra's stays under --hydra-help).
app_name: gandi
header: |
  gandi: learn an action sampler from a planner's search experience (GANDI, AAAI 2018).

  python -m gandi.main [group=option ...] [key=value ...]          one run
  python -m gandi.main --multirun key=a,b ...                       a sweep (one job per combination)
  python -m gandi.main experiment=paper_stow                        a paper set-up (a sweep)
  python -m gandi.main --cfg job                                    the composed config, values resolved
footer: |
  Stages (stage=all): collect search experience with the uniform sampler (cached under
  collect.cache_dir and shared by runs), train the sampler (checkpoints every
  train.checkpoint_every epochs), select the best epoch on eval.select_trials instances, and
  evaluate it on eval.repetitions held-out instances. stage=collect or stage=train stop early.

  Outputs: outputs/runs/<date>/<time>_<domain>_<model>_seed<N>/ (a sweep: outputs/multirun/...):
  results.json, config_resolved.yaml, checkpoints/, tb/ (tensorboard --logdir outputs).
  A run folder holding a finished run of the same settings is skipped: relaunch a sweep with
  hydra.sweep.dir=<its folder> to resume it. overwrite=true replaces a finished run.
  Then: python -m gandi.report <sweep folder>; python -m gandi.diagnose domain=<domain>.
  Bad input exits with status 2 and one line (error: <key>: <what> (got <value>)), except
  Hydra's own refusals while it composes (a wrong type, an unknown key or preset): several lines,
  status 1. Ctrl-C prints the command that resumes the run (resume=<folder> or resume=last does
  the same). HYDRA_FULL_ERROR=1 shows the traceback.
  Hydra's own flags: --hydra-help.
template: |
  ${hydra.help.header}
  == Groups (group=option) ==
  domain       bin_packing (default), bin_packing_wide, stow, reconfiguration, toy_gmm, corridor (the smallest)
  model        the sampler: uniform, gan (on-target actions), gan_unweighted (the whole tree),
               gandi (default: importance ratio + bootstrap), gan_weighted, cvae,
               sir (uniform candidates resampled by the ratio, no GAN)
  arch         dense (default), conv (the paper's conv stacks; stow and reconfiguration)
  optim        stable (default: Adam 2e-4, EMA of G), paper (the appendix's Adam 1e-3)
  planner      dfs (default, backtracking), dfs_strict, bfs, greedy, astar
  train        default, paper (500 epochs)
  eval         default
  experiment   paper_bin_packing, paper_bin_packing_equal_steps, paper_stow, paper_reconfiguration
  hydra/launcher  basic (default), joblib (hydra.launcher.n_jobs=N), local (submitit), slurm

  == Main keys (key=value) ==
  seed, device (cpu | cuda[:N]), stage (all | collect | train), overwrite, threads
  train.episodes      training episodes (successful uniform searches) to learn from
  train.max_epochs    GAN epochs (train.max_steps: or a step budget)
  train.batch_size, train.checkpoint_every
  train.seeds         e.g. [0,1,2]: these seeds in one job (seed<N>/ each), trained as one batch
  eval.repetitions    held-out instances of the final evaluation (100)
  eval.select_every, eval.select_trials   which epochs selection tests, on how many instances
  eval.time_limit     seconds per search (null: the planner's count budget)
  eval.workers        processes for selection and evaluation
  eval.uniform_mix    share of a learned sampler's actions drawn uniformly
  eval.compare_uniform  also evaluate the uniform sampler on the same instances
  planner.k, planner.reconsider, planner.reconsider_penalty, planner.budget.max_samples
  domain.context      omega (the paper's) | state (bin packing, stow)
  model.importance.alpha, model.importance.clip_quantile   (gandi, gan_weighted)
  collect.cache_dir   where experience and instances are cached

  ${hydra.help.footer}
