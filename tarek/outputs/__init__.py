"""What a run leaves behind: the summary, metrics, warnings, time series, plots and the run folder."""
