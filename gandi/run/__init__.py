"""Running a job: the stages of a run in order, the toy's and the planning domains' experiments,
the diagnostics, and the command-line edge's helpers."""
