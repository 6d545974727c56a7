"""beamavc: active vibration control of flexible beams.

The public API is imported lazily so that ``import beamavc`` (and the
``beamavc`` command line) start fast; numpy and scipy load on first use.

>>> from beamavc import Beam, LumpedBeam
>>> LumpedBeam(Beam(), n_elements=5).modes().frequencies_hz.round(1)
array([ 16.1, 103. , 291.9, 563.9, 839.4])
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"  # the one place (pyproject.toml reads it: dynamic version)

_EXPORTS = {
    "Beam": "beam",
    "PAPER_SPECIMEN": "beam",
    "SlendernessWarning": "beam",
    "LumpedBeam": "lumped",
    "stiffness_factor": "lumped",
    "Modes": "modal",
    "participation_factors": "modal",
    "RayleighDamping": "damping",
    "ModalDamping": "damping",
    "NO_DAMPING": "damping",
    "PAPER_DAMPING": "damping",
    "FrequencyResponse": "frf",
    "frequency_response": "frf",
    "receptance_matrix": "frf",
    "frequency_grid": "frf",
    "FeedbackLoop": "control",
    "VelocityFeedback": "control",
    "PDController": "control",
    "LTIController": "control",
    "StructurallyStableController": "control",
    "critical_gain": "control",
    "best_damping_gain": "control",
    "root_locus": "control",
    "compare_pairs": "control",
    "structural_stability": "control",
    "internal_stability": "control",
    "simulate": "simulation",
    "SimulationResult": "simulation",
    "InitialCondition": "simulation",
    "release_state": "simulation",
    "Actuator": "simulation",
    "FEBeam": "fem",
    "PiezoPatch": "transducers",
    "ActiveStrut": "transducers",
    "PointForce": "transducers",
    "PointMoment": "transducers",
    "StrainSensor": "transducers",
    "Accelerometer": "transducers",
    "DisplacementSensor": "transducers",
    "VelocitySensor": "transducers",
    "instrument": "transducers",
    "transducers": None,
    "FEStructure": "fe_structure",
    "Structure": "structure",
    "Segment": "structure",
    "PointMass": "structure",
    "Spring": "structure",
    "ElasticSupport": "structure",
    "build_model": "models",
    "node_for": "positions",
    "exact": None,
    "MatrixModel": "matrix_model",
    "StructuralModel": "model",
    "DofMap": "model",
    "node_at": "positions",
    "nodes_at": "positions",
    "convergence_study": "studies",
    "spillover_study": "studies",
    "placement_study": "studies",
    "load_sweep": "studies",
    "run_sweep": "studies",
    "read_plant": "plant_io",
    "ImportedPlant": "plant_io",
    "h2_norm": "norms",
    "hinf_norm": "norms",
    "hankel_singular_values": "reduction",
    "balanced_truncation": "reduction",
    "modal_truncation": "reduction",
    "modal_gramians": "gramians",
    "modal_norms": "gramians",
    "plant_critical_gain": "control.plant_margins",
    "plant_response": "simulation.plant_response",
    "modal_index_study": "studies.placement_index",
    "ModalModel": "measured",
    "read_uff": "measured",
    "write_uff": "measured",
    "identify": "measured",
    "correlate": "measured",
    "update_model": "measured",
    "measured": None,
    "studies": None,
    "metrics": None,
    "simulation": None,
    "continuum": None,
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        module = _EXPORTS[name]
        if module is None:
            return importlib.import_module(f".{name}", __name__)
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'beamavc' has no attribute {name!r}")


def __dir__():
    return __all__


if TYPE_CHECKING:  # pragma: no cover
    from . import continuum  # noqa: F401
    from .beam import PAPER_SPECIMEN, Beam, SlendernessWarning  # noqa: F401
    from .damping import NO_DAMPING, PAPER_DAMPING, ModalDamping, RayleighDamping  # noqa: F401
    from .fem import FEBeam  # noqa: F401
    from .frf import FrequencyResponse, frequency_grid, frequency_response, receptance_matrix  # noqa: F401
    from .lumped import LumpedBeam, stiffness_factor  # noqa: F401
    from .matrix_model import MatrixModel  # noqa: F401
    from .modal import Modes, participation_factors  # noqa: F401
    from .model import DofMap, StructuralModel  # noqa: F401
