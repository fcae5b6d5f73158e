"""The platform's tables, one module per aggregate; importing this package registers them all."""

from app.models.base import Base, UTCDateTime
from app.models.run import Evaluation, EvaluationStatus, Run, RunBatch, RunKind, RunStatus

__all__ = [
    "Base",
    "Evaluation",
    "EvaluationStatus",
    "Run",
    "RunBatch",
    "RunKind",
    "RunStatus",
    "UTCDateTime",
]
