"""Running a module's docstring examples from a test (pytest's testpaths collect doctests under shared/ only)."""

from __future__ import annotations

import doctest
import importlib
from types import ModuleType


def assert_examples_pass(module: ModuleType | str, require_examples: bool = True) -> None:
    """Run ``module``'s doctests (a module or its dotted name); fail on any failure, or on none to run."""
    if isinstance(module, str):
        module = importlib.import_module(module)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{module.__name__}: {result.failed} of {result.attempted} examples failed"
    if require_examples:
        assert result.attempted > 0, f"{module.__name__} has no examples"
