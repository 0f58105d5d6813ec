"""``python -m spectraltraj``: the ``spectraltraj`` console script."""
import sys

from spectraltraj.cli import main

sys.exit(main())
