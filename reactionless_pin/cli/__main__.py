"""``python -m reactionless_pin.cli``: the ``reactionless`` command."""

import sys

from . import main

sys.exit(main())
