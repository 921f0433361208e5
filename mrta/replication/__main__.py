"""``python -m mrta.replication``: the replication's commands (:mod:`mrta.replication.commands`)."""

from mrta.cli import run
from mrta.replication.commands import build_parser

run(build_parser)
