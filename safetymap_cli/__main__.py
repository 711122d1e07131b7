import sys

from safetymap_cli import main

sys.exit(main())
