"""``python -m feeddrive`` runs the command line."""

from .cli import main

main()
