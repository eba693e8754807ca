# GAN training budget: whichever of max_epochs / max_steps (generator steps) comes first.
episodes: 20            # planning domains: train on the first N collected episodes
max_epochs: ${oc.select:domain.train_epochs,100}   # the domain's choice, else 100
max_steps: null
batch_size: 32
checkpoint_every: ${eval.select_every}  # epoch_XXX.pt stride: the epochs selection tests (null: the final epoch only)
last_every_seconds: 10  # full training state (last.pt) at most this often, and at the end
figure_every: 10        # TensorBoard scatter of generated vs target samples
histograms: true        # weight and w_hat histograms in TensorBoard
histogram_every: 10
progress_every_seconds: 5
seeds: null            # e.g. [0,1,2]: these seeds in one job, a run folder each (seed<N>/), trained as one batch
