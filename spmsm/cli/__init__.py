"""The command line, ``python -m spmsm COMMAND``."""
from spmsm.cli.common import main

__all__ = ["main"]
