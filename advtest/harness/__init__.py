"""Episode runner, lockstep loop, parallel backends, JSONL records, run/study orchestration."""
