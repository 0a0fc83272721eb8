"""Firing tables and fitting factors: `firing_table` (a shot's table by range, with the perturbation columns)
and `fitting_factors` (seed 000's elevation-dependent fitting factors for rockets). It may import `flight/`, `inputs/`,
`projectiles/`, `physics/` and the top-level modules."""
