"""`python -m mjgait …`: the command line (cli.py), as the `mjgait` script."""

from mjgait.cli import main

raise SystemExit(main())
