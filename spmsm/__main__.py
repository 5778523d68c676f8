import sys

from spmsm.cli import main

sys.exit(main())
