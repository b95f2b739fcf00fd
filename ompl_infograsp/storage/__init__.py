"""Files the program writes: output folders that never clobber (``folders``) and append-only JSON-lines logs that survive being killed (``jsonlog``)."""
