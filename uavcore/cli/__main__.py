import sys

from uavcore.cli import main

sys.exit(main())
