"""The edge where files come in: `shot` (shot TOML), `scene` (case TOML: scene, marks, measurements),
`observations` (session TOML and observation CSV) and `examples` (the shipped example files); TOML and CSV here,
validated dataclasses out, every bad value an `InputError` naming the file and the field. It may import `projectiles/`,
`physics/` and the top-level modules. One exception, deferred inside `observations.load_session`: the check of a
session's `candidate_effects` names against `diagnosis.effects.CATALOGUE` (the effects -> observations -> effects
cycle of issue 10, which stays until one effect is one object, item 3). Model files are parsed in
`diagnosis/model_file.py`, because reading one means applying effects."""
