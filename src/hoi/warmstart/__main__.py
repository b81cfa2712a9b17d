"""``python -m hoi.warmstart``: the workflow's warm job server (:func:`hoi.warmstart.main`)."""

import sys

from hoi.warmstart import main

sys.exit(main())
