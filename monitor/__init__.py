"""Live condition monitor: ingest, comparator, alerts, MCAP and Rerun logging."""
