"""Recorded data: free-running records, identification, replay, estimation on records."""
