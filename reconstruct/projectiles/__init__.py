"""What is fired: the `Projectile` dataclass, the bullets database (`bullets`, shipped as
`reconstruct._bullets_db`, and `bullet_info`, what `reconstruct bullets` shows) and the rocket model (`rocket`). It may
import `physics/` and the top-level modules. `bullets` and `rocket` import each other inside functions (a rocket is
a bullets_db entry; the database builds rockets); that cycle stays deferred."""
