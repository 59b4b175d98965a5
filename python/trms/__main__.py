import sys

from trms.cli import main

sys.exit(main())
