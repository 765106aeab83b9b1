"""`python -m gist_sim.cli`: the same as `gist-sim`."""

import sys

from gist_sim.cli.commands import main

sys.exit(main())
