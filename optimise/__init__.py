"""Study files and the constrained optimiser of the joint design.

``python -m optimise run studies/sroc.yaml`` is the workbench's main job.
"""

from .input_errors import InputFileError, StudyError
from .problem import CONSTRAINTS, Evaluation, Problem
from .study import Study, load_study, parse_study

__all__ = [
    "CONSTRAINTS",
    "Evaluation",
    "InputFileError",
    "Problem",
    "Study",
    "StudyError",
    "load_study",
    "parse_study",
]
