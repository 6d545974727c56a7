"""Every example in the package's docstrings runs and prints what it shows.

The examples are documentation a user copies into a notebook; an example whose
printed value drifted from the code (a plate's free dofs once read 20 where the
supports leave 16) teaches the wrong thing. Each module with a ``>>>`` example
is run by :mod:`doctest`; the app's (which needs bokeh and a browser) is skipped.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import numpy as np
import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "beamavc"
#: modules whose examples need an optional extra or a running server
NOT_RUN = {"beamavc.app"}


def _modules() -> list[str]:
    out = []
    for path in sorted(SRC.rglob("*.py")):
        if ">>>" not in path.read_text(encoding="utf-8"):
            continue
        parts = path.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name not in NOT_RUN:
            out.append(name)
    return out


def test_there_are_examples():
    assert len(_modules()) >= 15


@pytest.mark.skipif(np.lib.NumpyVersion(np.__version__) < "2.0.0",
                    reason="the examples print numpy 2's scalar reprs")
@pytest.mark.parametrize("name", _modules())
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS
                             | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f"{name}: no example collected"
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
