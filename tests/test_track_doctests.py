"""The runnable examples in services/track's docstrings (testpaths only collect doctests under shared/)."""

from __future__ import annotations

import pytest

from tests.examples import assert_examples_pass

MODULES = ["depth", "ground", "kalman", "segment", "simulate"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    assert_examples_pass(f"services.track.{name}")
