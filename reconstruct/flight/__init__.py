"""Forward flight of a shot: `integrate` (the batched RK4 / Dormand-Prince integrator with events and dense
output), `trajectory` (the result and its summary), `shot_path` (what a shot asks of its path: start state, events,
output times, the Trajectory built from an integration), `simulate` (one shot through its solver) and `solvers/`
(point mass, flat fire, MPM, 6-DOF, the compiled point-mass engine). It may import `inputs/` (a `Shot` comes in),
`projectiles/`, `physics/` and the top-level modules."""
