import sys

from beat2g1.cli import main

sys.exit(main())
