"""The runnable examples in services/track's docstrings (testpaths only collect doctests under shared/)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["depth", "ground", "kalman", "segment", "simulate"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"services.track.{name}")
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert result.attempted > 0, f"services.track.{name} has no examples"
    assert result.failed == 0
