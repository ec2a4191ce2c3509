"""python -m analysis plot DIR|LOG [--out FIGDIR] [--trial K]"""

import sys

from .cli import main

sys.exit(main())
