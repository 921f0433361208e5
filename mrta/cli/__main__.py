"""``python -m mrta.cli``: the ``mrta`` command."""

from mrta.cli import run

run()
