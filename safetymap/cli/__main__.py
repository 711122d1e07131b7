import sys

from safetymap.cli import main

sys.exit(main())
