"""Issue 33 item 6: wrong values into the public API are one ValueError/TypeError line.

The table of cases and the engine are in :mod:`api_probe` (``python tests/api_probe.py``
prints every outcome): each public callable gets a valid baseline call, then every
parameter in turn gets each hostile value (None, a string, -1, 0, NaN, inf, 1e308, 10^12,
True, 1j, 2.5, [], a 2 x 3 array, NaNs, a foreign object). On the first 125 cases
(7,996 calls) 684 calls broke the rule before the fixes: AttributeError 488, IndexError
43, numpy's LinAlgError 15, OverflowError 12, UFuncTypeError 8, MemoryError 4,
ZeroDivisionError 1, 3 timeouts and 110 nonsense values accepted silently; 87 call sites
more answered with a Python/numpy-internal message ("could not convert string to float",
"the truth value of an array is ambiguous"); the 17 cases added next found several dozen more.
"""

from __future__ import annotations

import importlib
import inspect
import warnings

import pytest
from api_probe import CASES, Case, probe, problems

#: public modules whose exports the probe covers
MODULES = ("beamavc", "beamavc.control", "beamavc.measured", "beamavc.structures",
           "beamavc.embedded", "beamavc.transducers", "beamavc.simulation")

#: exported callables not in the table, each with the reason
EXEMPT = {
    # results and records the package builds (not called by users with their values)
    **dict.fromkeys((
        "FrequencyResponse", "ImportedPlant", "Modes", "SimulationResult", "DofMap",
        "Crossing", "LQGController", "Margins", "MimoResponse", "NyquistData",
        "RobustResult", "SpilloverVerdict", "Tuning", "BestDamping", "ClosedLoop",
        "CriticalGain", "InternalStability", "LoopAnalysis", "ModeDamping",
        "PairComparison", "Realisation", "RootLocus", "SamplingSummary",
        "StructuralStability", "Correlation", "Identification", "PointMatch",
        "PointPairing", "StabilisationChart", "UffData", "UpdateResult", "Cascade",
        "EmbeddedChannels", "EmbeddedController", "EmbeddedStateSpace",
        "FixedPointCascade", "LoopVerdict", "Channel", "Instrumentation", "Section",
        "ModalModel", "Parameter"), "a result type built by the package"),
    # protocols, base classes, warnings and errors
    **dict.fromkeys(("StructuralModel", "Controller", "ScalableController", "Disturbance",
                     "MotionSensor", "SlendernessWarning", "PositiveFeedbackWarning",
                     "MeshRefinementWarning", "UffError"),
                    "a protocol, base class, warning or error type"),
    # file readers and writers: their hostile inputs are files (tests/test_fuzz_cli.py,
    # tests/test_hostile.py)
    **dict.fromkeys(("read_plant", "read_uff", "write_uff", "read_frfs", "load_sweep",
                     "run_sweep", "read_matrix_market", "read_op4", "write_matrix_market",
                     "write_export", "from_skfem", "from_nastran", "read_bulk", "read_dmig",
                     "read_dmig_cards", "read_op2", "read_op2_matrices"),
                    "a file reader or writer"),
    # predicates that answer for any object
    **dict.fromkeys(("is_transducer", "has_transducers", "reads_own_feedthrough"),
                    "a predicate: any object has an answer"),
    # long studies and fits (each call seconds to minutes): their options are checked by
    # the shared validators the probe exercises elsewhere
    **dict.fromkeys(("convergence_study", "identify", "update_model", "correlate", "lsfd",
                     "pair_points", "sweep_sample_rate", "sweep_word_length",
                     "verify_in_loop", "space_frame", "MimoLoop", "tune_iff",
                     "frequency_crossings"),
                    "slow, or needs measured data the table does not build"),
}


def _exports():
    seen, out = set(), []
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in mod.__all__:
            with warnings.catch_warnings():     # an old module alias (beamavc.studies)
                warnings.simplefilter("ignore", DeprecationWarning)
                obj = getattr(mod, attr)
            if callable(obj) and not inspect.ismodule(obj) and id(obj) not in seen:
                seen.add(id(obj))
                out.append((attr, obj))
    return out


def test_every_public_callable_is_probed_or_exempt_with_a_reason():
    covered = set()
    for case in CASES:
        fn = case.target()
        covered |= {id(fn), id(getattr(fn, "__func__", fn))}
    missing = [name for name, obj in _exports()
               if id(obj) not in covered and name not in EXEMPT]
    assert missing == [], f"add a Case to tests/api_probe.py (or an EXEMPT reason): {missing}"


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_hostile_values_are_a_value_or_type_error(case):
    rows = list(probe(case))
    assert rows[0][1] == "(baseline)" and rows[0][3] == "ok", rows[0]
    bad = problems(rows)
    assert bad == [], "\n".join(" | ".join(map(str, b))[:200] for b in bad)


# ------------------------------------------------------------------ the probe itself
def _raw(x):
    return x.missing_attribute                      # AttributeError on anything


def _silent(x: float = 1.0):
    return x                                        # accepts anything


def _naming_nothing(x: float = 1.0):
    return float(x) + 0.0                           # "could not convert string to float"


def _good(x: float = 1.0):
    from beamavc._validation import check_positive

    return check_positive("x", x)


@pytest.mark.parametrize("fn, expected", [
    (_raw, "raw AttributeError"),
    (_silent, "accepted"),
    (_naming_nothing, "ValueError naming nothing"),
])
def test_the_probe_reports_what_it_must(fn, expected):
    case = Case(fn.__name__, lambda: fn, lambda: dict(x=1.0))
    kinds = {b[3] for b in problems(list(probe(case)))}
    assert expected in kinds


def test_the_probe_passes_a_checked_parameter():
    case = Case("good", lambda: _good, lambda: dict(x=1.0))
    rows = list(probe(case))
    assert len(rows) == 16 and problems(rows) == []


def test_check_array_refuses_complex_values_for_a_real_parameter():
    """numpy's float conversion of a complex array drops the imaginary part with only a
    ComplexWarning: a real parameter given complex values is one ValueError naming it;
    a complex array whose imaginary part is zero is its real part, silently."""
    import warnings

    import numpy as np

    from beamavc._validation import check_array

    with pytest.raises(ValueError, match=r"^load must be forces \[N\] \(real\), got complex "
                                         r"values \(\|imag\| up to 2\)$"):
        check_array("load", np.array([1.0, 2.0 - 2.0j]), "forces [N]")
    with pytest.raises(ValueError, match="got complex values"):
        check_array("load", [1.0, 3j], "forces [N]")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = check_array("load", np.array([1.0 + 0j, 2.0]), "forces [N]")
    assert a.dtype == float and a.tolist() == [1.0, 2.0]
    assert check_array("h", np.array([1j]), "responses", complex_=True)[0] == 1j
