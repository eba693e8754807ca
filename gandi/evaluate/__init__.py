"""Planning trials with a sampler (selection and evaluation), and the toy's metrics."""
