"""Monte Carlo campaigns: runs, store, executors, summaries, baselines."""
