"""``python -m feeddrive.cli`` runs the command line."""

from . import main

main()
