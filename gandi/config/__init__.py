"""The Hydra boundary: the structured schema, validation, resolvers and the run's settings."""
