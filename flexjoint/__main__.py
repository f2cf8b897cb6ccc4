"""``python -m flexjoint …``: the command line (see :mod:`flexjoint.cli`)."""
from .cli import main

raise SystemExit(main())
