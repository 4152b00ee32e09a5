"""`python -m hexjax ...` runs the command line as `hexjax ...` does."""

import sys

from hexjax.cli import main

sys.exit(main())
