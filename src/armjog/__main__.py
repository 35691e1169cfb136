"""``python -m armjog``: the same command line as the ``armjog`` script."""

from armjog.cli.main import main

raise SystemExit(main())
