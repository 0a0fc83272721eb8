"""Everything that leaves the program: the JSON and Markdown reports (`report`, `case_report`,
`diagnose_report`), provenance, rerun recordings (`recording`, `recording_case`, `recording_diagnose`; rerun is a
deferred heavy import) and all-or-nothing file writing (`outputs`: inputs never replaced, outputs written
atomically). It may import `inverse/`, `diagnosis/`, `firing/`, `flight/`, `inputs/` and everything below them, never
`validation/`, `tui/` or `cli/`."""
