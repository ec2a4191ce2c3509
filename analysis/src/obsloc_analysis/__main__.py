"""python -m obsloc_analysis plot DIR|LOG ... | compare --a DIR... --b DIR... (cli.py)"""

import sys

from .cli import main

sys.exit(main())
