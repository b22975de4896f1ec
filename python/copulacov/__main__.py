import sys

from copulacov.cli import main

sys.exit(main())
