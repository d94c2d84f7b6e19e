"""``python -m virhc``: the same CLI as the ``virhc`` console script."""
import sys

from .host.cli import main

sys.exit(main())
