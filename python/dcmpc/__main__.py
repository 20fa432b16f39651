"""``python -m dcmpc``: the same as the ``dcmpc`` console script."""
import sys

from .cli import main

sys.exit(main())
