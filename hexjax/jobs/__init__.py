"""The jobs of the command line: a validated `Config` in, run-directory files out.

Only these modules and `hexjax.cli` see a `Config`; `convert` turns one into the pytrees the
library takes, once.
"""
