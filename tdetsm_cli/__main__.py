"""``python -m tdetsm_cli`` is the ``tdetsm`` command."""

from .faces.cli import main

main()
