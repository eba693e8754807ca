"""Search without learning: the planner, its samplers' protocol and the uniform samplers, domains,
search experience and instance caches. Imports no torch and no matplotlib."""
