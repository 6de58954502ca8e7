"""python -m dct_cosim: the command line (as the dct-cosim script)."""

from dct_cosim.cli import main

raise SystemExit(main())
