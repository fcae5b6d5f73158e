"""Study files: the TOML a researcher writes, validated into frozen models.

A study file names its groups (a domain and the conditions its participants write, one per
session), the session plan, the procedures, the questionnaires, the consent text and an
optional debrief.
``parse_study`` reports every problem of a file at once, each with its place in the file,
in words meant for the researcher who wrote it.

No time limit: TOML has no null, so ``time_limit_minutes = 0`` means "no time limit" and is
stored as None; leaving the key out means the default, 45 minutes.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, Literal, TypeGuard

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from app.rl.agents.config import CONDITIONS
from app.rl.domains.registry import ALIASES, DOMAINS, DomainSpec, get_domain

ASSETS_DIR = Path(__file__).resolve().parents[2] / "study_assets"
STUDIES_DIR = ASSETS_DIR / "studies"
TUTORIALS_DIR = ASSETS_DIR / "tutorials"

PARTICIPANT_CONDITIONS = ("QA", "QR", "QS", "QRS")
"""What a participant can be asked to write; Q, the baseline, needs nothing from them."""
DEMOGRAPHICS = ("age", "gender", "degree", "major", "rl_experience")
TIME_LIMIT_RANGE = (1, 600)
NO_TIME_LIMIT = 0
"""The value of ``time_limit_minutes`` that means no time limit (stored as None)."""
TILE_CODING_DOMAINS = ("pursuit",)
"""Domain names whose QA may be tile coding (the domains with a tiles(state) template)."""

SLUG = re.compile(r"[a-z0-9]+(-[a-z0-9]+)*")
ITEM_KEY = re.compile(r"[a-z0-9]+([_-][a-z0-9]+)*")
SLUG_RULE = "lowercase letters, digits and single dashes between them, like 'exp1-soccer'"
ITEM_KEY_RULE = "lowercase letters and digits, with single '-' or '_' between them, like 'more_time'"
STUDY_ERROR = "study"
ADDED_LATER: dict[tuple[str, ...], object] = {
    ("tlx", "enabled"): True,
    ("debrief",): None,
    ("interview",): None,
    ("procedures", "verdict"): "matched_within_se",
}
"""Fields added after studies were first stored, by place, with their defaults: a study's data leaves
them out at their default, so that an unchanged file keeps its fingerprint, and so its version."""

Loc = tuple[str | int, ...]
Problem = tuple[Loc, str]


class StudyFileError(ValueError):
    """A study file that is not a valid study; ``problems`` lists each as "place: what is wrong"."""

    def __init__(self, problems: list[str], source: str = "study file") -> None:
        self.problems = problems
        self.source = source
        super().__init__("\n".join(f"{source}: {problem}" for problem in problems))


# Raw input, tolerated whatever its shape: checks below run even when a field is mistyped.


def _raw(data: object) -> Mapping[str, Any]:
    """The fields of a model's input, as a mapping (empty if it is neither a table nor a model)."""
    if isinstance(data, BaseModel):
        return {name: getattr(data, name) for name in type(data).model_fields}
    if isinstance(data, Mapping):
        return data
    return {}


def _is_int(value: object) -> TypeGuard[int]:
    """A whole number, and not a boolean."""
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> TypeGuard[int | float]:
    """A whole or decimal number, and not a boolean."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _list(value: object) -> list[Any]:
    """The value if it is a list, else an empty one."""
    return value if isinstance(value, list) else []


def _strings(value: object) -> list[tuple[int, str]]:
    """The text items of a list, with their positions (nothing if it is not a list)."""
    if not isinstance(value, list):
        return []
    return [(index, item) for index, item in enumerate(value) if isinstance(item, str)]


def _quoted(names: Iterable[str]) -> str:
    """Names for a message: 'a', 'b', 'c'."""
    return ", ".join(repr(name) for name in names)


def _suggestion(word: str, known: Iterable[str]) -> str:
    """A "did you mean" hint when a known name is close to the word, else nothing."""
    close = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _not_blank(raw: Mapping[str, Any], *names: str) -> Iterator[Problem]:
    """Text fields that are present but empty."""
    for name in names:
        value = raw.get(name)
        if isinstance(value, str) and not value.strip():
            yield (name,), "must not be empty"


def _duplicates(items: list[tuple[int, str]], what: str) -> Iterator[Problem]:
    """Each repeated entry, at its second and later places."""
    first: dict[str, int] = {}
    for index, item in items:
        if item in first:
            yield (index,), f"{item!r} is already {what}[{first[item]}]"
        else:
            first[item] = index


def _prefixed(prefix: Loc, problems: Iterable[Problem]) -> Iterator[Problem]:
    """Problems of a part, placed under it."""
    for loc, message in problems:
        yield (*prefix, *loc), message


def _known_domain(value: object) -> DomainSpec | None:
    """The domain a group names, if that is a known versioned id."""
    return DOMAINS.get(value) if isinstance(value, str) else None


def _error(loc: Loc, message: str, data: object) -> InitErrorDetails:
    """A problem as pydantic carries it (the message passes through as the context's text)."""
    return InitErrorDetails(
        type=PydanticCustomError(STUDY_ERROR, "{message}", {"message": message}), loc=loc, input=data
    )


def _carried(error: Mapping[str, Any]) -> InitErrorDetails:
    """A field error found inside, passed on unchanged beside this model's own problems."""
    if error["type"] == STUDY_ERROR:
        return _error(tuple(error["loc"]), error["ctx"]["message"], error["input"])
    return InitErrorDetails(
        type=error["type"], loc=error["loc"], input=error["input"], ctx=error.get("ctx") or {}
    )


class StudyModel(BaseModel):
    """A frozen part of a study file; its own checks run even when some fields are mistyped."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """What is wrong with the part beyond its fields' types (nothing by default)."""
        return iter(())

    @classmethod
    def prepared(cls, data: object) -> object:
        """The input with defaults that depend on other fields filled in (unchanged by default)."""
        return data

    @model_validator(mode="wrap")
    @classmethod
    def _check_everything(cls, data: object, handler: Callable[[object], Any]) -> Any:
        """Type errors and the part's own problems, all reported together."""
        data = cls.prepared(data)
        errors: list[InitErrorDetails] = []
        model = None
        try:
            model = handler(data)
        except ValidationError as exc:
            errors = [_carried(error) for error in exc.errors()]
        errors += [_error(loc, message, data) for loc, message in cls.problems(_raw(data))]
        if errors:
            raise ValidationError.from_exception_data(cls.__name__, errors)
        return model


class Consent(StudyModel):
    """The consent page: a versioned text; the record keeps the version each participant agreed to."""

    version: str
    text: str
    """Markdown."""

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """Version and text must say something."""
        yield from _not_blank(raw, "version", "text")


class SessionPlan(StudyModel):
    """How long each session lasts, how far apart sessions are, and how condition orders are chosen."""

    time_limit_minutes: int | None = 45
    """Minutes of editing per session; None is no limit (written ``time_limit_minutes = 0``)."""
    spacing_days: float = 7
    """Days from submitting one session until the next opens; 0 opens it at once."""
    order: Literal["permutations", "latin_square", "chosen"] = "permutations"
    """Counterbalancing of the condition order: all permutations, or a Williams Latin square; or
    "chosen": participants put the conditions in their own order (Experiment 3's experts did),
    starting from a balanced one."""

    @field_validator("time_limit_minutes", mode="before")
    @classmethod
    def _zero_is_no_limit(cls, value: object) -> object:
        """TOML has no null: 0 stands for no time limit."""
        return None if _is_int(value) and value == NO_TIME_LIMIT else value

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """The time limit and spacing must be in range."""
        low, high = TIME_LIMIT_RANGE
        limit = raw.get("time_limit_minutes")
        if _is_int(limit) and limit != NO_TIME_LIMIT and not low <= limit <= high:
            rule = f"must be {low} to {high} minutes, or {NO_TIME_LIMIT} for no time limit"
            yield ("time_limit_minutes",), f"{rule} (not {limit})"
        spacing = raw.get("spacing_days")
        if _is_number(spacing) and not (math.isfinite(spacing) and spacing >= 0):
            yield ("spacing_days",), f"must be 0 or more days (not {spacing})"


class Group(StudyModel):
    """Participants who work in one domain, one condition per session."""

    key: str
    """Slug, unique in the study."""
    title: str
    domain: str
    """A versioned domain id such as 'soccer-v1'."""
    conditions: list[str]
    """The conditions participants write, one per session; the order is counterbalanced."""
    options: dict[str, bool] = {}
    """The domain's study options (fields of its options dataclass) that differ from the defaults."""
    tile_coding: bool = False
    """QA written as tiles(state) (Pursuit only)."""
    weight: int = 1
    """Relative share of participants in balanced assignment."""

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """Key, domain, conditions, options, tile coding and weight, each checked on its own."""
        yield from _not_blank(raw, "title")
        key = raw.get("key")
        if isinstance(key, str) and not SLUG.fullmatch(key):
            yield ("key",), f"{key!r} is not a valid key: use {SLUG_RULE}"
        yield from cls.domain_problems(raw.get("domain"))
        yield from _prefixed(("conditions",), cls.condition_problems(raw.get("conditions")))
        spec = _known_domain(raw.get("domain"))
        if spec is not None:
            yield from _prefixed(("options",), cls.option_problems(raw.get("options"), spec))
            if raw.get("tile_coding") is True:
                yield from cls.tile_coding_problems(spec, raw.get("conditions"))
        weight = raw.get("weight")
        if _is_int(weight) and weight < 1:
            yield ("weight",), f"must be 1 or more (not {weight})"

    @classmethod
    def domain_problems(cls, domain: object) -> Iterator[Problem]:
        """The domain must be a known versioned id."""
        if not isinstance(domain, str) or domain in DOMAINS:
            return
        if domain in ALIASES:
            yield (
                ("domain",),
                (
                    f"use the versioned id {ALIASES[domain]!r} rather than {domain!r}, "
                    "so the study records which version of the game it ran"
                ),
            )
            return
        hint = _suggestion(domain, DOMAINS)
        yield ("domain",), f"unknown domain {domain!r}{hint}; known domains: {_quoted(sorted(DOMAINS))}"

    @classmethod
    def condition_problems(cls, conditions: object) -> Iterator[Problem]:
        """Known participant conditions, none twice, at least one."""
        if isinstance(conditions, list) and not conditions:
            yield (), "must name at least one condition (one per session)"
        allowed = _quoted(PARTICIPANT_CONDITIONS)
        for index, condition in _strings(conditions):
            if condition == "Q":
                yield (
                    (index,),
                    (
                        f"'Q' is the baseline: participants write nothing for it, and it is evaluated "
                        f"beside their agents anyway (see procedures.evaluation_agents); allowed: {allowed}"
                    ),
                )
            elif condition not in PARTICIPANT_CONDITIONS:
                yield (index,), f"unknown condition {condition!r}; allowed: {allowed}"
        yield from _duplicates(_strings(conditions), "listed at conditions")

    @classmethod
    def option_problems(cls, options: object, spec: DomainSpec) -> Iterator[Problem]:
        """Option names must be the domain's."""
        if not isinstance(options, Mapping):
            return
        known = [option.name for option in dataclasses.fields(spec.options_type)]
        for name in options:
            if name not in known:
                hint = _suggestion(name, known)
                yield (name,), f"unknown option of {spec.id}{hint}; known options: {_quoted(known)}"

    @classmethod
    def tile_coding_problems(cls, spec: DomainSpec, conditions: object) -> Iterator[Problem]:
        """Tile coding is a form of QA, and only some domains have it."""
        if spec.name not in TILE_CODING_DOMAINS:
            offered = _quoted(sorted(i for i, s in DOMAINS.items() if s.name in TILE_CODING_DOMAINS))
            yield ("tile_coding",), f"{spec.id} has no tile coding (only {offered} has)"
        elif isinstance(conditions, list) and "QA" not in conditions:
            yield ("tile_coding",), "tile coding is how participants write QA, and this group has no QA"


class Procedures(StudyModel):
    """The domain procedures a study uses: the participant's test, and the researchers' evaluation."""

    test: str = "test"
    """Run when the participant presses "Run test"."""
    evaluation: str = "evaluate"
    """Run by researchers on every submitted agent."""
    evaluation_agents: list[str] = Field(default_factory=lambda: ["Q"])
    """Agents evaluated per participant, where the group supplies them (see StudyFile.agents_to_evaluate).

    A study file's default: Q and every condition a group collects."""
    verdict: Literal["matched_within_se", "strict"] = "matched_within_se"
    """When an agent counts as beneficial against its baseline: better on average, or better
    than or equal to it asymptotically within one standard error ("matched_within_se", the
    paper's "outperformed or matched"); or better on either score ("strict")."""

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """Known conditions, none twice, and the baseline among them."""
        yield from _not_blank(raw, "test", "evaluation")
        agents = raw.get("evaluation_agents")
        for index, agent in _strings(agents):
            if agent not in CONDITIONS:
                yield ("evaluation_agents", index), f"unknown agent {agent!r}; allowed: {_quoted(CONDITIONS)}"
        repeated = _duplicates(_strings(agents), "listed at evaluation_agents")
        yield from _prefixed(("evaluation_agents",), repeated)
        if isinstance(agents, list) and "Q" not in agents:
            yield ("evaluation_agents",), "must include 'Q': every agent is judged against the baseline"


class Tlx(StudyModel):
    """NASA-TLX after every session: raw, or weighted by the 15 pairwise comparisons as well."""

    enabled: bool = True
    """False: no TLX page (Experiment 3's experts were interviewed instead)."""
    weights: bool = False


class LikertItem(StudyModel):
    """A 10-point item: 1 at the left anchor, 10 at the right; the raw answer is stored."""

    key: str
    text: str
    left: str
    """The anchor for 1."""
    right: str
    """The anchor for 10."""
    reverse_keyed: bool = False
    """A higher answer means less of what the item asks about; analysis flips it (11 - answer)."""

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """A usable key and wording."""
        key = raw.get("key")
        if isinstance(key, str) and not ITEM_KEY.fullmatch(key):
            yield ("key",), f"{key!r} is not a valid key: use {ITEM_KEY_RULE}"
        yield from _not_blank(raw, "text", "left", "right")


class Likert(StudyModel):
    """The questionnaire after the TLX; no items means no Likert page."""

    version: str
    items: list[LikertItem]

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """A version, and every item key once."""
        yield from _not_blank(raw, "version")
        items = raw.get("items")
        keys = [(index, _raw(item).get("key")) for index, item in enumerate(_list(items))]
        text_keys = [(index, key) for index, key in keys if isinstance(key, str)]
        for (index,), message in _duplicates(text_keys, "the key of items"):
            yield ("items", index, "key"), message


class InterviewQuestion(StudyModel):
    """A question a researcher asks after the sessions; the answer is typed in per participant."""

    key: str
    text: str

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """A usable key and wording."""
        key = raw.get("key")
        if isinstance(key, str) and not ITEM_KEY.fullmatch(key):
            yield ("key",), f"{key!r} is not a valid key: use {ITEM_KEY_RULE}"
        yield from _not_blank(raw, "text")


class Interview(StudyModel):
    """The interview after the last session (the paper's Appendix B for its experts)."""

    questions: list[InterviewQuestion]

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """At least one question, and every key once."""
        questions = raw.get("questions")
        if isinstance(questions, list) and not questions:
            yield ("questions",), "must list at least one question (or leave [interview] out)"
        keys = [(index, _raw(item).get("key")) for index, item in enumerate(_list(questions))]
        text_keys = [(index, key) for index, key in keys if isinstance(key, str)]
        for (index,), message in _duplicates(text_keys, "the key of questions"):
            yield ("questions", index, "key"), message


class Debrief(StudyModel):
    """A text shown once after the last session, before the thank-you page."""

    text: str
    """Markdown."""

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """The text must say something."""
        yield from _not_blank(raw, "text")


class StudyFile(StudyModel):
    """A whole study, as validated from its file."""

    slug: str
    title: str
    description: str = ""
    consent: Consent
    demographics: list[str] = Field(default_factory=lambda: list(DEMOGRAPHICS))
    sessions: SessionPlan = Field(default_factory=SessionPlan)
    groups: list[Group]
    procedures: Procedures = Field(default_factory=Procedures)
    tlx: Tlx = Field(default_factory=Tlx)
    likert: Likert
    debrief: Debrief | None = None
    """None: the last session ends on the thank-you page."""
    interview: Interview | None = None
    """None: no interview; researchers type the answers in on the participant's page."""

    def session_count(self) -> int:
        """Sessions per participant: one per condition of a group (all groups have as many)."""
        return len(self.groups[0].conditions)

    def group(self, key: str) -> Group:
        """The group with this key."""
        for group in self.groups:
            if group.key == key:
                return group
        raise KeyError(f"study {self.slug!r} has no group {key!r}; its groups: {_quoted(self.group_keys())}")

    def group_keys(self) -> list[str]:
        """The groups' keys, in file order."""
        return [group.key for group in self.groups]

    def agents_to_evaluate(self, key: str) -> list[str]:
        """The evaluation agents a group's participants supply (Q, its conditions, QRS from QR and QS)."""
        conditions = self.group(key).conditions
        return [agent for agent in self.procedures.evaluation_agents if agent_available(agent, conditions)]

    def as_dict(self) -> dict[str, Any]:
        """The study as plain JSON data (fields added later left out at their defaults: see ADDED_LATER)."""
        data = self.model_dump(mode="json")
        for place, default in ADDED_LATER.items():
            *tables, name = place
            table = data
            for key in tables:
                table = table[key]
            if table[name] == default:
                del table[name]
        return data

    @classmethod
    def prepared(cls, data: object) -> object:
        """Evaluation agents, when the file leaves them out: Q and every condition the groups collect."""
        if not isinstance(data, Mapping | BaseModel):
            return data
        raw = _raw(data)
        procedures = raw.get("procedures", {})
        if isinstance(procedures, Procedures) and "evaluation_agents" not in procedures.model_fields_set:
            agents = default_evaluation_agents(raw.get("groups"))
            procedures = procedures.model_copy(update={"evaluation_agents": agents})
        elif isinstance(procedures, Mapping) and "evaluation_agents" not in procedures:
            procedures = {**procedures, "evaluation_agents": default_evaluation_agents(raw.get("groups"))}
        else:
            return data
        return {**raw, "procedures": procedures}

    @classmethod
    def problems(cls, raw: Mapping[str, Any]) -> Iterator[Problem]:
        """The study's own fields, then what the groups and procedures must agree on."""
        slug = raw.get("slug")
        if isinstance(slug, str) and not SLUG.fullmatch(slug):
            yield ("slug",), f"{slug!r} is not a valid slug: use {SLUG_RULE}"
        yield from _not_blank(raw, "title")
        yield from _prefixed(("demographics",), demographic_problems(raw.get("demographics")))
        groups = [(index, _raw(group)) for index, group in enumerate(_list(raw.get("groups")))]
        yield from _prefixed(("groups",), group_set_problems(raw.get("groups"), groups))
        yield from _prefixed(("procedures",), procedure_problems(_raw(raw.get("procedures")), groups))


def demographic_problems(questions: object) -> Iterator[Problem]:
    """Known demographic questions, none twice."""
    for index, question in _strings(questions):
        if question not in DEMOGRAPHICS:
            hint = _suggestion(question, DEMOGRAPHICS)
            yield (index,), f"unknown question {question!r}{hint}; known: {_quoted(DEMOGRAPHICS)}"
    yield from _duplicates(_strings(questions), "listed at demographics")


def group_set_problems(value: object, groups: list[tuple[int, Mapping[str, Any]]]) -> Iterator[Problem]:
    """At least one group, keys unique, and as many conditions (sessions) in each."""
    if isinstance(value, list) and not value:
        yield (), "the study needs at least one group ([[groups]])"
    keys = [(index, group["key"]) for index, group in groups if isinstance(group.get("key"), str)]
    for (index,), message in _duplicates(keys, "the key of groups"):
        yield (index, "key"), message
    sized = [(index, group) for index, group in groups if isinstance(group.get("conditions"), list)]
    if not sized:
        return
    first_index, first = sized[0]
    sessions = len(first["conditions"])
    for index, group in sized[1:]:
        count = len(group["conditions"])
        if count != sessions:
            yield (
                (index, "conditions"),
                (
                    f"has {count} condition(s) but {_group_name(first_index, first)} has {sessions}: "
                    "every group needs the same number, as each condition is one session"
                ),
            )


def procedure_problems(
    procedures: Mapping[str, Any], groups: list[tuple[int, Mapping[str, Any]]]
) -> Iterator[Problem]:
    """Procedures every group's domain has, and evaluation agents some group can supply."""
    domains = [
        (index, group, spec) for index, group in groups if (spec := _known_domain(group.get("domain")))
    ]
    for field in ("test", "evaluation"):
        name = procedures.get(field, Procedures.model_fields[field].default)
        if not isinstance(name, str) or not name.strip():
            continue
        for index, group, spec in domains:
            if name not in spec.procedures:
                owner = _group_name(index, group)
                known = _quoted(sorted(spec.procedures))
                yield (
                    (field,),
                    f"{name!r} is not a procedure of {spec.id} (the domain of {owner}); known: {known}",
                )
    first_places: dict[str, int] = {}
    for position, agent in _strings(procedures.get("evaluation_agents")):
        first_places.setdefault(agent, position)
    collecting = [(index, group) for index, group in groups if isinstance(group.get("conditions"), list)]
    for agent, position in first_places.items():
        if collecting and not any(agent_available(agent, group["conditions"]) for _, group in collecting):
            names = [_group_name(index, group) for index, group in collecting]
            yield ("evaluation_agents", position), missing_agent_message(agent, names)


def _group_name(index: int, group: Mapping[str, Any]) -> str:
    """A group as messages name it: groups[1] ('pursuit')."""
    key = group.get("key")
    return f"groups[{index}] ({key!r})" if isinstance(key, str) else f"groups[{index}]"


def agent_available(agent: str, conditions: list[Any]) -> bool:
    """An agent a group can be evaluated on: the baseline, a condition it collects, or QRS from QR and QS."""
    if agent == "Q" or agent in conditions or agent not in CONDITIONS:
        return True
    return agent == "QRS" and "QR" in conditions and "QS" in conditions


def missing_agent_message(agent: str, groups: list[str]) -> str:
    """Why no group can supply an agent for evaluation."""
    one = len(groups) == 1
    if agent == "QRS":
        lacking = f"{groups[0]} collects neither QRS nor" if one else "no group collects QRS, or"
        return (
            "QRS agents are built from a participant's QR and QS agents (or written as QRS), "
            f"and {lacking} both QR and QS"
        )
    if one:
        return f"{groups[0]} does not collect {agent} agents: it is not among its conditions"
    return f"no group collects {agent} agents: it is not among the conditions of {_and(groups)}"


def _and(names: list[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def default_evaluation_agents(groups: object) -> list[str]:
    """Q and every condition some group collects, in the standard order."""
    collected = {
        condition for group in _list(groups) for _, condition in _strings(_raw(group).get("conditions"))
    }
    return ["Q", *(condition for condition in CONDITIONS if condition != "Q" and condition in collected)]


# Messages: pydantic's findings in the researcher's words.

TOML_KINDS = {
    "string_type": "text (in quotes)",
    "int_type": "a whole number",
    "float_type": "a number",
    "bool_type": "true or false",
    "list_type": 'a list, like ["a", "b"]',
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
}


def describe_value(value: object) -> str:
    """A TOML value as a researcher would name it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"the whole number {value}"
    if isinstance(value, float):
        return f"the number {value}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the text {shown!r}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a table"
    return "a date or time"


def format_loc(loc: Iterable[str | int]) -> str:
    """A place in the file: groups[0].options.builtin_shaping."""
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            name = part if re.fullmatch(r"[A-Za-z0-9_-]+", part) else f'"{part}"'
            text += f".{name}" if text else name
    return text or "(the whole file)"


def _is_model(annotation: Any) -> bool:
    """Whether the annotation is a model class."""
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _annotation_at(loc: Iterable[str | int]) -> Any:
    """The declared type of the field at this place, if the place is a field."""
    annotation: Any = StudyFile
    for part in loc:
        if isinstance(part, int):
            continue
        model = _inner_model(annotation)
        field = model.model_fields.get(part) if _is_model(model) else None
        if field is None:
            return None
        annotation = field.annotation
    return annotation


def _model_at(loc: Iterable[str | int]) -> type[BaseModel] | None:
    """The model class whose table sits at this place, if any."""
    model = _inner_model(_annotation_at(loc))
    return model if _is_model(model) else None


def _inner_model(annotation: Any) -> Any:
    """The model inside list[X], X | None and the like, or the annotation itself."""
    origin = typing.get_origin(annotation)
    if origin in (list, typing.Union, types.UnionType):
        for argument in typing.get_args(annotation):
            found = _inner_model(argument)
            if _is_model(found):
                return found
    return annotation


def explain(error: Mapping[str, Any]) -> str:
    """One pydantic finding as "place: what is wrong"."""
    loc = tuple(error["loc"])
    kind = error["type"]
    value = error.get("input")
    ctx = error.get("ctx") or {}
    if kind == STUDY_ERROR:
        message = str(ctx.get("message", error["msg"]))
    elif kind == "missing":
        message = missing_message(loc)
    elif kind == "extra_forbidden":
        message = unknown_field_message(loc)
    elif kind in TOML_KINDS:
        message = f"must be {expected_kind(kind, loc)}, not {describe_value(value)}"
    elif kind == "literal_error":
        message = f"must be {ctx.get('expected', 'one of the allowed values')}, not {describe_value(value)}"
    else:
        message = str(error["msg"])
    return f"{format_loc(loc)}: {message}"


def expected_kind(kind: str, loc: Loc) -> str:
    """What a mistyped value should have been, in TOML's terms."""
    annotation = _annotation_at(loc)
    if kind == "list_type" and typing.get_origin(annotation) is list and _is_model(_inner_model(annotation)):
        return f"[[{format_loc(loc)}]] tables"
    return TOML_KINDS[kind]


def missing_message(loc: Loc) -> str:
    """A required key or table that is not there, said the way the file would write it."""
    annotation = _annotation_at(loc)
    if _is_model(annotation):
        return f"required, but missing: add a [{format_loc(loc)}] table"
    if typing.get_origin(annotation) is list and _is_model(_inner_model(annotation)):
        return f"required, but missing: add [[{format_loc(loc)}]] tables"
    return "required, but missing"


def unknown_field_message(loc: Loc) -> str:
    """An unknown key, with the keys allowed at that place."""
    model = _model_at(loc[:-1])
    if model is None:
        return "unknown field"
    known = [name for name in model.model_fields]
    name = str(loc[-1])
    return f"unknown field{_suggestion(name, known)}; allowed here: {_quoted(known)}"


def file_order(loc: Iterable[str | int], data: object) -> list[int]:
    """A sort key for places: tables' fields in declared order, option names as the file has them."""
    key: list[int] = []
    annotation: Any = StudyFile
    node = data
    for part in loc:
        if isinstance(part, int):
            key.append(part)
            node = node[part] if isinstance(node, list) and 0 <= part < len(node) else None
            continue
        model = _inner_model(annotation)
        fields = list(model.model_fields) if _is_model(model) else []
        names = list(node) if isinstance(node, Mapping) else []
        if part in fields:
            key.append(fields.index(part))
        else:
            # Unknown fields and option names follow the known fields, in the file's order.
            key.append(len(fields) + (names.index(part) if part in names else len(names)))
        annotation = model.model_fields[part].annotation if part in fields else None
        node = node.get(part) if isinstance(node, Mapping) else None
    return key


def problems_of(exc: ValidationError, data: object = None) -> list[str]:
    """Every finding of a failed validation of ``data``, in the researcher's words, in order, each once."""
    problems: list[str] = []
    for error in sorted(exc.errors(), key=lambda error: file_order(error["loc"], data)):
        problem = explain(error)
        if problem not in problems:
            problems.append(problem)
    return problems


TOML_POSITION = re.compile(r"^(?P<message>.*) \(at line (?P<line>\d+), column (?P<column>\d+)\)$")


def toml_problem(exc: tomllib.TOMLDecodeError) -> str:
    """A TOML syntax error as "line L, column C: ..."."""
    text = str(exc)
    found = TOML_POSITION.match(text)
    if found is None:
        return f"TOML syntax error: {text}"
    return f"line {found['line']}, column {found['column']}: TOML syntax error: {found['message']}"


def parse_study(text: str, source: str = "study file") -> StudyFile:
    """A study file's TOML text as a validated study; StudyFileError lists every problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyFileError([toml_problem(exc)], source) from None
    try:
        return StudyFile.model_validate(data)
    except ValidationError as exc:
        raise StudyFileError(problems_of(exc, data), source) from None


def load_study_file(path: str | Path) -> StudyFile:
    """The study in a file on disk."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise StudyFileError([f"not UTF-8 text ({exc.reason} at byte {exc.start})"], str(path)) from None
    return parse_study(text, str(path))


def tutorial_text(domain_id: str, condition: str, tile_coding: bool = False) -> str:
    """The participant's tutorial (markdown) for a condition in a domain; QA_tiles.md for tile coding."""
    domain = get_domain(domain_id)
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; known: {_quoted(CONDITIONS)}")
    name = asset_name(condition, tile_coding)
    path = TUTORIALS_DIR / domain.name / f"{name}.md"
    if not path.is_file():
        raise FileNotFoundError(f"no tutorial for {name} in {domain.id}: expected the file {path}")
    return path.read_text(encoding="utf-8")


def asset_name(condition: str, tile_coding: bool) -> str:
    """The name of a condition's template and tutorial files: QA_tiles for QA written as tiles(state)."""
    return f"{condition}_tiles" if tile_coding and condition == "QA" else condition
