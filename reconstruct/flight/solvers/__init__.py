"""Solvers: each is a derivative function for the shared batched integrator plus what it needs.

`point_mass` (3-DOF, with Coriolis), `flat_fire`, `mpm` (modified point mass), `six_dof` (rigid body, bullets and
rockets) and `point_mass_fast` (the compiled point-mass engine; numba compiles on first use). They may import
`flight.integrate`, `flight.trajectory`, `flight.shot_path`, `projectiles/`, `physics/` and the top-level modules,
never `flight.simulate`, which imports them."""
