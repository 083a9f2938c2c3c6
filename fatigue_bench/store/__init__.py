"""Run folders on disk: the files, the journal and its records, the CSV mirror, the
finished table's aggregates, and the one reader of a run folder (the run record)."""
