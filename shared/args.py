"""Command-line parsing shared by every ``waggle`` command: coordinates of any sign.

argparse reads an argument that starts with ``-`` as an option unless it looks like a plain negative number,
so ``--pose -0.85,4.02,3.11`` or ``--from -12,-23.5`` failed with "expected one argument" (a map's origin, and
so any point on it, may lie at negative coordinates). :class:`ArgumentParser` also takes a comma-separated list
of numbers as a value; nothing else about parsing changes.

>>> p = ArgumentParser(prog="demo")
>>> _ = p.add_argument("--pose")
>>> _ = p.add_argument("--to")
>>> p.parse_args(["--pose", "-0.85,4.02,3.11", "--to", "-12,-23.5"])
Namespace(pose='-0.85,4.02,3.11', to='-12,-23.5')
>>> p.parse_args(["--pose", "-3"]).pose
'-3'
"""

from __future__ import annotations

import argparse
import re

#: A number, or several separated by commas, the first one negative: "-3", "-.5", "-0.85,4.02,3.11", "-1e3,2".
_NEGATIVE_NUMBERS = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,\s*-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$")


class ArgumentParser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` that accepts negative numbers and coordinate lists as values."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # argparse consults this pattern before deciding that "-..." is an option (a private hook, stable since
        # Python 3.2; tests/test_args.py fails if a Python release drops it)
        self._negative_number_matcher = _NEGATIVE_NUMBERS
