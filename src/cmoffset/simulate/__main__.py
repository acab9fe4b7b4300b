"""python -m cmoffset.simulate --config config.yaml --out data/synthetic"""

import sys

from cmoffset.simulate.mission import main

sys.exit(main())
