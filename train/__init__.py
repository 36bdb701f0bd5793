"""Training of steering policies (installed as ``chute_env.train``)."""
