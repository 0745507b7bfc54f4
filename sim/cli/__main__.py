"""``python -m ridgeflow.sim.cli``: the ``ridgeflow`` command."""

import sys

from ridgeflow.sim.cli.main import main

sys.exit(main())
