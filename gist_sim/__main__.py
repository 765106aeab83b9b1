"""`python -m gist_sim`: the same as `gist-sim` (and `python -m gist_sim.cli`)."""

import sys

from gist_sim.cli.commands import main

sys.exit(main())
