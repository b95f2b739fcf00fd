"""Experiments over many runs: paired closed-loop trials (``trials``, ``trial_summary``), OMPL-format benchmarks (``bench``, ``ompl_log``) and the parallel job runner (``sweep``)."""
