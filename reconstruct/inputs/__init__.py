"""The edge where files come in: `shot` (shot TOML), `scene` (case TOML: scene, marks, measurements),
`observations` (session TOML and observation CSV) and `examples` (the shipped example files); TOML and CSV here,
validated dataclasses out, every bad value an `InputError` naming the file and the field. It may import `projectiles/`,
`physics/` and the top-level modules (a session's `candidate_effects` are checked against the catalogue by
`diagnosis.diagnose`, not here). Model files are parsed in `diagnosis/model_file.py`, because reading one means
applying effects."""
