"""The benchmark: submission format and validator, the paper's metrics, scoring, and baselines."""
