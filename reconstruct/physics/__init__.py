"""The physics of the air and of a body in it: the atmosphere (standard, station, sounding), wind fields, drag
curves, aerodynamic coefficient sets, gyroscopic stability and rocket motors. It may import only the top-level
`units`, `errors`, `constants` and `limits`. One exception, deferred inside `aero.for_projectile`: it looks a
projectile's [aero] table up in `projectiles.bullets` (bullets imports aero, so the lookup stays inside the function)."""
