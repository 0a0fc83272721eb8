"""`reconstruct validate`: the seed papers' and peers' published tables reproduced under their own
assumptions (`validate`, `group`, `validation_seeds`, `validation_seed000`, `validation_seed003`). It may import every
computing folder (`diagnosis/`, `firing/`, `flight/`, `inputs/`, `projectiles/`, `physics/`) and the top-level
modules, never `output/`, `tui/` or `cli/`."""
