# metaroom_storage: the SQLite observation store (arrives with the Observation store issue).
