"""The platform's tables, one module per aggregate; importing this package registers them all."""

from app.models.base import Base, UTCDateTime
from app.models.event import AuditEvent, PageEvent
from app.models.expert import InterviewAnswer, SubmissionTag
from app.models.participant import Consent, Demographics, Page, Participant
from app.models.questionnaire import LikertAnswer, TlxResponse
from app.models.researcher import Researcher, Role, StudyAssistant
from app.models.run import Evaluation, EvaluationStatus, Run, RunBatch, RunKind, RunStatus
from app.models.session import CodeSnapshot, SessionStatus, SnapshotReason, StudySession, Submission
from app.models.study import Study, StudyVersion
from app.models.worker import WorkerHeartbeat

__all__ = [
    "AuditEvent",
    "Base",
    "CodeSnapshot",
    "Consent",
    "Demographics",
    "Evaluation",
    "EvaluationStatus",
    "InterviewAnswer",
    "LikertAnswer",
    "Page",
    "PageEvent",
    "Participant",
    "Researcher",
    "Role",
    "Run",
    "RunBatch",
    "RunKind",
    "RunStatus",
    "SessionStatus",
    "SnapshotReason",
    "Study",
    "StudyAssistant",
    "StudySession",
    "StudyVersion",
    "Submission",
    "SubmissionTag",
    "TlxResponse",
    "UTCDateTime",
    "WorkerHeartbeat",
]
