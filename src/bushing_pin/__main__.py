"""``python -m bushing_pin`` runs the CLI."""

import sys

from bushing_pin.cli import main

sys.exit(main())
