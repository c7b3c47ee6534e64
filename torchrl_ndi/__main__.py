"""``python -m torchrl_ndi``: the ``torchrl-ndi`` command (see :mod:`torchrl_ndi.cli`)."""
import sys

from torchrl_ndi.cli import main

if __name__ == "__main__":
    sys.exit(main())
