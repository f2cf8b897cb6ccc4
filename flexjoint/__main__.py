"""``python -m flexjoint …``: the command line (see :mod:`flexjoint.cli`)."""
from flexjoint.cli import main

raise SystemExit(main())
