"""``python -m ctxmem`` runs the ``ctxmem`` command."""

import sys

from ctxmem.cli import main

sys.exit(main())
