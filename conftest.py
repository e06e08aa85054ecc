"""Repository-wide pytest configuration: doctests of shared/, services/ and sim_bridge/.

``pyproject.toml`` collects the docstring examples of every module in those
packages (``--doctest-modules``). A few modules import an optional extra at
the top; where that extra is not installed their doctests are reported as
skipped, with the reason from :data:`NEEDS_EXTRA`, instead of failing to
import. Nothing else is skipped: a project module that fails to import is an
error, as it should be.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent

#: module file (relative to the repo) -> (the import it needs, the extra that provides it)
NEEDS_EXTRA: dict[str, tuple[str, str]] = {
    "services/detect/train.py": ("torch", "train"),
    "services/detect/model_def.py": ("torch", "train"),
}


def _missing_extra(path: Path) -> str | None:
    """Why ``path``'s doctests cannot run here, or None if they can."""
    try:
        key = path.resolve().relative_to(REPO).as_posix()
    except ValueError:
        return None
    need = NEEDS_EXTRA.get(key)
    if need is None or importlib.util.find_spec(need[0]) is not None:
        return None
    return f"{key}: needs {need[0]} (pip install -e '.[{need[1]}]')"


class _ExtraMissing(pytest.Item):
    """Stands for a module's doctests when the extra it imports is absent."""

    def __init__(self, *, reason: str, **kwargs) -> None:
        super().__init__(**kwargs)
        self.reason = reason

    def runtest(self) -> None:
        pytest.skip(self.reason)

    def reportinfo(self):
        return self.path, None, f"doctests of {self.name}"


class _ExtraMissingModule(pytest.File):
    def __init__(self, *, reason: str, **kwargs) -> None:
        super().__init__(**kwargs)
        self.reason = reason

    def collect(self):
        yield _ExtraMissing.from_parent(self, name=self.path.name, reason=self.reason)


@pytest.hookimpl(wrapper=True)
def pytest_collect_file(file_path: Path, parent):
    collected = yield
    reason = _missing_extra(file_path) if file_path.suffix == ".py" else None
    if reason is None:
        return collected
    # Drop the doctest collector (it would import the module and fail) and report one skip instead.
    kept = [c for c in collected if type(c).__name__ != "DoctestModule"]
    return kept + [_ExtraMissingModule.from_parent(parent, path=file_path, reason=reason)]
