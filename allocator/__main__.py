"""``python -m allocator`` is the ``wavetol`` command."""

import sys

from .cli import main

sys.exit(main())
