"""Session-log analysis: MCAP to pandas, metrics, statistics and plots (arrives with step 3)."""
