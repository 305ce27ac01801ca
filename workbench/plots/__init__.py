"""Figures of manoeuvres, runs, replays and campaigns."""
