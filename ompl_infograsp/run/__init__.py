"""One run from a YAML config: validated options (``config``, ``trial_options``), the pipeline end to end (``pipeline``) and the result folder (``results``)."""
