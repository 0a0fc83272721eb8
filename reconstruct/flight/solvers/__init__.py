"""Solvers: each is a derivative function for the shared batched integrator plus what it needs."""
