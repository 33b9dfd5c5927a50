"""``python -m tdetsm_cli`` is the ``tdetsm`` command."""

from .cli import main

main()
