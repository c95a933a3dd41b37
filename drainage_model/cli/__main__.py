"""``python -m drainage_model.cli``: the ``drainage`` command."""

import sys

from .app import main

sys.exit(main())
