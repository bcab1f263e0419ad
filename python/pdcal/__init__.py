"""pdcal: kinematic calibration of the 5-DOF double-driven parallel mechanism PUU-2PR(RPRR)S.

Units in the Python API are the engine's: millimetres and radians. Files and CLI flags use
millimetres and degrees, said in the column or key name (``x_mm``, ``alpha_deg``).
"""
from __future__ import annotations

from . import _core
from ._core import PdcalError
from .mechanism import (
    ERROR_NAMES,
    DescribedMechanism,
    Mechanism,
    error_keys,
    errors_from_dict,
    errors_to_dict,
    load_errors,
    random_errors,
)
from .kinematics import FkResult, IkResult, WorkspaceResult, fk, ik, tool_pose, workspace_check, workspace_grid
from .identification import Calibration, Measurements, identify, load_calibration, save_calibration, tracker_noise
from .model import analyze_identifiability, identifiability, validate_model
from . import campaign  # simulate, compensate, study
from . import planning  # plan, plot_plan
from . import measurement  # import_points (a tracker's point list)

__version__ = _core.__version__

__all__ = [
    "campaign",
    "planning",
    "measurement",
    "analyze_identifiability", "identifiability", "validate_model",
    "Calibration", "Measurements", "identify", "load_calibration", "save_calibration", "tracker_noise",
    "DescribedMechanism",
    "ERROR_NAMES",
    "FkResult",
    "IkResult",
    "Mechanism",
    "PdcalError",
    "WorkspaceResult",
    "error_keys",
    "errors_from_dict",
    "errors_to_dict",
    "fk",
    "ik",
    "load_errors",
    "random_errors",
    "tool_pose",
    "workspace_check",
    "workspace_grid",
]
