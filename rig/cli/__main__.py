"""``python -m rig.cli``: the ``hwm`` command, for a checkout without the installed script."""

import sys

from rig.cli.main import main

sys.exit(main())
