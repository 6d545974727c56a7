import os
import signal
import sys
from pathlib import Path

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
