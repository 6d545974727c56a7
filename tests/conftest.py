import importlib.util
import os
import shutil
import signal
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).parent))

# A shell without job control starts background jobs with SIGINT ignored, and children
# inherit an ignored signal: the interruption tests would then send SIGINT to CLI
# processes that cannot receive it. A handled signal is reset to the default on exec,
# so handling it here gives every child the disposition a terminal user has.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

from hypothesis import settings

# CI runs the property tests on a fixed set of examples (reproducible verdicts);
# locally hypothesis explores new examples on every run.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


# ------------------------------------------------------------------ optional extras
# One marker for every test that needs something the README's test command does not
# install: ``@pytest.mark.needs("bokeh")``, ``pytestmark = pytest.mark.needs("cc")``.
# Without it the test skips with the reason below; CI's second phase installs the extras
# and runs ``pytest -m needs``. An unknown name is an error, not a silent skip.
CHROMIUM = os.environ.get("BEAMAVC_CHROMIUM", "/usr/bin/chromium")


def _module(name):
    def present():
        try:
            return importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a parent package missing or a None in sys.modules
            return False
    return present


def _compiler():
    return next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None) is not None


#: name -> (available?, what to install)
EXTRAS = {
    "bokeh": (_module("bokeh"), "the 'app' extra: pip install 'beamavc[app]'"),
    "distributed": (_module("distributed"), "the 'dask' extra: pip install 'beamavc[dask]'"),
    "pyarrow": (_module("pyarrow"), "the 'parquet' extra: pip install 'beamavc[parquet]'"),
    "pandas": (_module("pandas"), "pandas: pip install 'beamavc[pandas]'"),
    "latex2mathml": (_module("latex2mathml"), "the 'docs' extra: pip install 'beamavc[docs]'"),
    "playwright": (_module("playwright"), "Playwright (pip install playwright; no browser "
                                          "download: it drives the system Chromium)"),
    "chromium": (lambda: Path(CHROMIUM).exists(),
                 f"Chromium at {CHROMIUM} (Debian: apt-get install chromium; or set "
                 "BEAMAVC_CHROMIUM)"),
    "skfem": (_module("skfem"), "the 'skfem' extra: pip install 'beamavc[skfem]'"),
    "nastran": (_module("pyNastran"), "the 'nastran' extra: pip install 'beamavc[nastran]'"),
    "pyyeti": (_module("pyyeti"), "pyyeti, an independent Nastran OP2 / bulk data reader used as "
                                  "an oracle in tests only: pip install --no-deps pyyeti"),
    "flint": (_module("flint"), "the 'certify' extra: pip install 'beamavc[certify]'"),
    "cc": (_compiler, "a C compiler on PATH (cc, gcc or clang)"),
}


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "needs(*names): needs optional extras, a browser or a compiler "
                   f"({', '.join(EXTRAS)}); skipped with the reason when absent")


def missing(*names):
    """The reasons of the ``names`` (keys of ``EXTRAS``) that are absent, ``[]`` if none."""
    unknown = [n for n in names if n not in EXTRAS]
    if unknown:
        raise pytest.UsageError(f"needs(): unknown {unknown}; known: {', '.join(EXTRAS)}")
    return [EXTRAS[n][1] for n in names if not EXTRAS[n][0]()]


def pytest_runtest_setup(item):
    names = [n for mark in item.iter_markers("needs") for n in mark.args]
    reasons = missing(*names)
    if reasons:
        pytest.skip("needs " + "; ".join(dict.fromkeys(reasons)))


# ------------------------------------------------------------------ isolation
@pytest.fixture(autouse=True)
def _fresh_secular_problems():
    """Each test starts without the secular problems an earlier test left to share
    (``control._secular_shared``: certified roots, anchors, frequency grids), so which
    path a test takes does not depend on the tests before it. Imported only when a test
    has loaded it (the CLI start-up tests check what is imported)."""
    yield
    shared = sys.modules.get("beamavc.control._secular_shared")
    if shared is not None:
        shared.forget()
