"""Static leaderboard site generated from stored result files (reads result JSON only)."""
