"""``python -m trms.tools.fuzz``: the fuzz command on its own."""

import sys

from trms.tools.fuzz import main

if __name__ == "__main__":
    sys.exit(main())
