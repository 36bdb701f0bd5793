"""Benchmarks of the model and of controllers (installed as ``chute_env.eval``)."""
