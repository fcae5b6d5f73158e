"""Study files: the built-in studies, the tutorials, and every kind of problem a file can have."""

from __future__ import annotations

import copy
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from app.rl.agents.config import HOOKS_OF_CONDITION
from app.rl.domains.registry import get_domain
from app.rl.hooks import load_hooks
from app.studies.schemas import (
    STUDIES_DIR,
    TUTORIALS_DIR,
    Group,
    SessionPlan,
    StudyFile,
    StudyFileError,
    load_study_file,
    parse_study,
    tutorial_text,
)
from app.studies.service import definition_sha256

TEMPLATES_DIR = STUDIES_DIR.parent / "templates"
STUDY_FILES = sorted(STUDIES_DIR.glob("*.toml"))
START_STATES = {
    "soccer": (1, 4, 6, 3, 1),
    "pursuit": (3, -2, 4, 1),
    "mario": (1, 1, 1, 4, 32, 0, 0, 7, 11, 10),
}
QUICK = settings(max_examples=40, deadline=None)


# A small TOML writer, so each test can state its study as data.


def toml_value(value: Any) -> str:
    """A TOML value: JSON's strings are TOML basic strings."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(value)


def toml_key(key: str) -> str:
    """A bare key when possible, else a quoted one."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def is_table_array(value: Any) -> bool:
    """A non-empty list of tables, written as [[...]]."""
    return isinstance(value, list) and bool(value) and all(isinstance(item, dict) for item in value)


def to_toml(data: dict[str, Any], prefix: str = "") -> str:
    """A nested dict as TOML text: scalars first, then tables and arrays of tables."""
    lines = [
        f"{toml_key(key)} = {toml_value(value)}"
        for key, value in data.items()
        if not isinstance(value, dict) and not is_table_array(value)
    ]
    for key, value in data.items():
        name = f"{prefix}{toml_key(key)}"
        if isinstance(value, dict):
            lines += ["", f"[{name}]", to_toml(value, f"{name}.")]
        elif is_table_array(value):
            for item in value:
                lines += ["", f"[[{name}]]", to_toml(item, f"{name}.")]
    return "\n".join(lines)


def base_study() -> dict[str, Any]:
    """The smallest valid study: one soccer group with two conditions."""
    return {
        "slug": "test-study",
        "title": "Test study",
        "consent": {"version": "1", "text": "You agree."},
        "groups": [{"key": "soccer", "title": "Soccer", "domain": "soccer-v1", "conditions": ["QS", "QA"]}],
        "likert": {
            "version": "1",
            "items": [{"key": "clarity", "text": "Clear?", "left": "No", "right": "Yes"}],
        },
    }


def study_with(**changes: Any) -> dict[str, Any]:
    """The base study with some top-level entries replaced."""
    return {**base_study(), **changes}


def group(**changes: Any) -> dict[str, Any]:
    """A valid soccer group with some fields replaced (None removes a field)."""
    fields = {"key": "soccer", "title": "Soccer", "domain": "soccer-v1", "conditions": ["QS", "QA"]}
    fields.update(changes)
    return {name: value for name, value in fields.items() if value is not None}


def parsed(data: dict[str, Any]) -> StudyFile:
    """The study in this data, through its TOML text."""
    return parse_study(to_toml(data), "test.toml")


def problems(data: dict[str, Any] | str) -> list[str]:
    """What parse_study reports for a file that must be refused."""
    text = data if isinstance(data, str) else to_toml(data)
    with pytest.raises(StudyFileError) as caught:
        parse_study(text, "test.toml")
    return caught.value.problems


def test_the_writer_round_trips_the_base_study() -> None:
    assert tomllib.loads(to_toml(base_study())) == base_study()


# The built-in studies.


def test_there_are_the_four_built_in_studies() -> None:
    assert [path.stem for path in STUDY_FILES] == ["demo", "exp1-soccer", "exp2-pursuit", "exp3-experts"]


@pytest.mark.parametrize("path", STUDY_FILES, ids=lambda path: path.stem)
def test_every_built_in_study_parses_and_is_named_by_its_slug(path: Path) -> None:
    study = load_study_file(path)
    assert study.slug == path.stem
    assert study.consent.text.strip() and study.consent.version


@pytest.mark.parametrize(
    ("slug", "sessions"), [("exp1-soccer", 2), ("exp2-pursuit", 3), ("exp3-experts", 3), ("demo", 2)]
)
def test_session_counts(slug: str, sessions: int) -> None:
    study = load_study_file(STUDIES_DIR / f"{slug}.toml")
    assert study.session_count() == sessions
    assert all(len(group.conditions) == sessions for group in study.groups)


def test_experiment_1_is_soccer_qs_and_qa_with_the_built_in_shaping() -> None:
    study = load_study_file(STUDIES_DIR / "exp1-soccer.toml")
    soccer = study.group("soccer")
    assert (soccer.domain, sorted(soccer.conditions)) == ("soccer-v1", ["QA", "QS"])
    assert soccer.options == {"builtin_shaping": True}
    assert (study.sessions.time_limit_minutes, study.sessions.spacing_days) == (45, 7)
    assert study.procedures.evaluation == "evaluate"
    assert study.tlx.weights is False
    items = {item.key: item for item in study.likert.items}
    assert list(items) == ["clarity", "complexity", "more_time", "appropriate"]
    assert (items["complexity"].left, items["complexity"].right) == ("Highly complex", "Simple")
    assert [key for key, item in items.items() if item.reverse_keyed] == ["complexity"]


def test_experiment_2_is_pursuit_and_mario_with_three_conditions_and_qrs_evaluated() -> None:
    study = load_study_file(STUDIES_DIR / "exp2-pursuit.toml")
    assert [(group.key, group.domain) for group in study.groups] == [
        ("pursuit", "pursuit-v1"),
        ("mario", "mario-v1"),
    ]
    assert all(sorted(group.conditions) == ["QA", "QR", "QS"] for group in study.groups)
    assert [group.weight for group in study.groups] == [1, 1], "two equal groups"
    assert study.group("pursuit").tile_coding is False and study.group("mario").tile_coding is False
    assert study.procedures.evaluation_agents == ["Q", "QA", "QR", "QS", "QRS"]
    assert study.sessions.time_limit_minutes == 45


def test_experiment_3_has_no_time_limit_and_evaluates_all_five_agents() -> None:
    study = load_study_file(STUDIES_DIR / "exp3-experts.toml")
    assert study.sessions.time_limit_minutes is None
    assert study.sessions.spacing_days == 0
    assert [group.domain for group in study.groups] == ["soccer-v1", "pursuit-v1", "mario-v1"]
    assert all(sorted(group.conditions) == ["QA", "QR", "QS"] for group in study.groups)
    assert study.group("pursuit").tile_coding is True
    assert study.procedures.evaluation == "evaluate-exp3"
    assert study.procedures.evaluation_agents == ["Q", "QA", "QR", "QS", "QRS"]
    assert study.likert.items == []
    assert study.tlx.enabled is False, "the paper's experts answered no TLX"


def test_the_demo_is_short_and_shows_the_weighted_tlx_and_a_debrief() -> None:
    study = load_study_file(STUDIES_DIR / "demo.toml")
    assert study.sessions.time_limit_minutes == 10
    assert study.sessions.spacing_days == 0
    assert study.tlx.enabled is True and study.tlx.weights is True
    assert len(study.likert.items) == 2
    assert study.debrief is not None and study.debrief.text.lstrip().startswith("# ")


@pytest.mark.parametrize("path", STUDY_FILES, ids=lambda path: path.stem)
def test_a_study_survives_its_plain_data(path: Path) -> None:
    study = load_study_file(path)
    data = json.loads(json.dumps(study.as_dict()))
    assert StudyFile.model_validate(data) == study


# Tutorials.


def built_in_sessions() -> set[tuple[str, str, bool]]:
    """Every (domain, condition, tile coding) a built-in study puts a participant in."""
    return {
        (group.domain, condition, group.tile_coding and condition == "QA")
        for path in STUDY_FILES
        for group in load_study_file(path).groups
        for condition in group.conditions
    }


def test_every_session_of_the_built_in_studies_has_a_tutorial() -> None:
    for domain, condition, tiles in built_in_sessions():
        assert tutorial_text(domain, condition, tile_coding=tiles).startswith("# ")


@pytest.mark.parametrize("domain", ["soccer", "pursuit", "mario"])
@pytest.mark.parametrize("condition", ["QA", "QR", "QS", "QRS"])
def test_each_participant_condition_has_a_tutorial(domain: str, condition: str) -> None:
    text = tutorial_text(f"{domain}-v1", condition)
    assert (TUTORIALS_DIR / domain / f"{condition}.md").read_text() == text
    for function in HOOKS_OF_CONDITION[condition]:
        assert f"`{function}(" in text
    assert "the pictures below" in text


def test_tile_coding_has_its_own_tutorial() -> None:
    assert "`tiles(state)`" in tutorial_text("pursuit-v1", "QA", tile_coding=True)
    assert "`abstract(state)`" in tutorial_text("pursuit-v1", "QA")


def test_a_missing_tutorial_says_which_file_it_expected() -> None:
    with pytest.raises(FileNotFoundError, match=r"no tutorial for Q in soccer-v1: expected the file .*Q\.md"):
        tutorial_text("soccer-v1", "Q")
    with pytest.raises(ValueError, match="unknown condition 'QZ'"):
        tutorial_text("soccer-v1", "QZ")


def tutorial_examples() -> list[Any]:
    """(domain, tutorial, condition, code) for every python example of every tutorial."""
    examples = []
    for page in sorted(TUTORIALS_DIR.glob("*/*.md")):
        blocks = re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
        for number, code in enumerate(blocks):
            condition = page.stem.removesuffix("_tiles")
            example = (page.parent.name, page.stem, condition, code)
            examples.append(pytest.param(*example, id=f"{page.parent.name}/{page.stem}/{number}"))
    return examples


@pytest.mark.parametrize(("domain", "page", "condition", "code"), tutorial_examples())
def test_tutorial_examples_run_in_their_template(domain: str, page: str, condition: str, code: str) -> None:
    tiles = page.endswith("_tiles")
    template = (TEMPLATES_DIR / domain / f"{page}.py").read_text()
    spec = get_domain(domain)
    hooks = load_hooks(template + "\n\n" + code, condition, spec.rules, tile_coding=tiles)
    state = START_STATES[domain]
    for name in HOOKS_OF_CONDITION[condition]:
        if name == "abstract" and tiles:
            hooks.tiles(state)
        elif name == "abstract":
            hooks.abstract(state)
        elif name == "shaping":
            hooks.shaping(state, 3, state)
        else:
            hooks.similar(state, 3)


# Defaults and conventions.


def test_defaults_fill_what_the_file_leaves_out() -> None:
    study = parsed(base_study())
    assert study.sessions == SessionPlan(time_limit_minutes=45, spacing_days=7, order="permutations")
    assert study.demographics == ["age", "gender", "degree", "major", "rl_experience"]
    assert (study.procedures.test, study.procedures.evaluation) == ("test", "evaluate")
    assert study.procedures.evaluation_agents == ["Q", "QA", "QS"]
    assert study.tlx.enabled is True and study.tlx.weights is False
    assert study.debrief is None
    assert study.groups[0].options == {} and study.groups[0].weight == 1


def test_the_tlx_can_be_switched_off() -> None:
    assert parsed(study_with(tlx={"enabled": False})).tlx.enabled is False
    assert problems(study_with(tlx={"enabled": "no"})) == [
        "tlx.enabled: must be true or false, not the text 'no'"
    ]


def test_a_debrief_is_a_text_and_nothing_else() -> None:
    study = parsed(study_with(debrief={"text": "# Thank you\n\nThe study was about..."}))
    assert study.debrief is not None and study.debrief.text.startswith("# Thank you")
    assert problems(study_with(debrief={"text": " "})) == ["debrief.text: must not be empty"]
    assert problems(study_with(debrief={"txt": "Thanks"})) == [
        "debrief.text: required, but missing",
        "debrief.txt: unknown field; did you mean 'text'?; allowed here: 'text'",
    ]
    assert problems(study_with(debrief="Thanks")) == ["debrief: must be a table, not the text 'Thanks'"]


def test_fields_added_later_keep_an_unchanged_files_fingerprint() -> None:
    plain = parsed(base_study())
    spelled_out = parsed(study_with(tlx={"enabled": True}))
    assert "debrief" not in plain.as_dict() and "enabled" not in plain.as_dict()["tlx"]
    assert definition_sha256(spelled_out) == definition_sha256(plain)
    switched_off = parsed(study_with(tlx={"enabled": False}, debrief={"text": "Thanks."}))
    assert switched_off.as_dict()["tlx"]["enabled"] is False
    assert switched_off.as_dict()["debrief"] == {"text": "Thanks."}
    assert StudyFile.model_validate(switched_off.as_dict()) == switched_off


def test_default_evaluation_agents_are_q_and_every_groups_conditions() -> None:
    pursuit = group(key="pursuit", domain="pursuit-v1", conditions=["QR", "QS"])
    study = parsed(study_with(groups=[group(), pursuit], procedures={"evaluation": "evaluate-exp3"}))
    assert study.procedures.evaluation_agents == ["Q", "QA", "QR", "QS"]
    assert study.agents_to_evaluate("soccer") == ["Q", "QA", "QS"]
    assert study.agents_to_evaluate("pursuit") == ["Q", "QR", "QS"]


def test_each_group_is_evaluated_on_the_agents_it_supplies() -> None:
    study = load_study_file(STUDIES_DIR / "exp1-soccer.toml")
    assert study.agents_to_evaluate("soccer") == ["Q", "QA", "QS"]
    experts = load_study_file(STUDIES_DIR / "exp3-experts.toml")
    assert experts.agents_to_evaluate("pursuit") == ["Q", "QA", "QR", "QS", "QRS"]


def test_zero_minutes_means_no_time_limit() -> None:
    study = parsed(study_with(sessions={"time_limit_minutes": 0}))
    assert study.sessions.time_limit_minutes is None
    assert study.as_dict()["sessions"]["time_limit_minutes"] is None


def test_models_are_frozen() -> None:
    study = parsed(base_study())
    with pytest.raises(ValidationError):
        study.slug = "other"


def test_group_by_key() -> None:
    study = parsed(base_study())
    assert study.group("soccer").domain == "soccer-v1"
    with pytest.raises(KeyError, match="has no group 'mario'; its groups: 'soccer'"):
        study.group("mario")


# Each kind of problem, with its place and its words.


def test_a_toml_syntax_error_gives_its_line_and_column() -> None:
    assert problems('slug = "x"\ntitle = \n') == ["line 2, column 9: TOML syntax error: Invalid value"]


def test_missing_fields_and_tables() -> None:
    data = base_study()
    del data["consent"], data["groups"][0]["domain"]
    assert problems(data) == [
        "consent: required, but missing: add a [consent] table",
        "groups[0].domain: required, but missing",
    ]
    assert "groups: required, but missing: add [[groups]] tables" in problems({"slug": "x"})


def test_wrong_types_name_the_toml_type_expected_and_given() -> None:
    data = study_with(sessions={"time_limit_minutes": "45", "spacing_days": True})
    data["groups"][0]["weight"] = 1.5
    data["likert"]["items"][0]["reverse_keyed"] = "yes"
    assert problems(data) == [
        "sessions.time_limit_minutes: must be a whole number, not the text '45'",
        "sessions.spacing_days: must be a number, not true",
        "groups[0].weight: must be a whole number, not the number 1.5",
        "likert.items[0].reverse_keyed: must be true or false, not the text 'yes'",
    ]


def test_tables_and_lists_in_the_wrong_shape() -> None:
    assert problems(study_with(groups="soccer", consent="yes")) == [
        "consent: must be a table, not the text 'yes'",
        "groups: must be [[groups]] tables, not the text 'soccer'",
    ]


def test_unknown_fields_list_the_allowed_ones_and_suggest_a_near_one() -> None:
    data = study_with(sessions={"spacing_day": 3}, colour="blue")
    assert problems(data) == [
        "sessions.spacing_day: unknown field; did you mean 'spacing_days'?; "
        "allowed here: 'time_limit_minutes', 'spacing_days', 'order'",
        "colour: unknown field; allowed here: 'slug', 'title', 'description', 'consent', "
        "'demographics', 'sessions', 'groups', 'procedures', 'tlx', 'likert', 'debrief', 'interview'",
    ]


def test_an_unknown_domain_lists_the_known_ones() -> None:
    assert problems(study_with(groups=[group(domain="socer-v1")])) == [
        "groups[0].domain: unknown domain 'socer-v1'; did you mean 'soccer-v1'?; "
        "known domains: 'mario-v1', 'pursuit-v1', 'soccer-v1'"
    ]


def test_a_short_domain_name_asks_for_the_versioned_id() -> None:
    assert problems(study_with(groups=[group(domain="pursuit", conditions=["QR", "QS"])])) == [
        "groups[0].domain: use the versioned id 'pursuit-v1' rather than 'pursuit', "
        "so the study records which version of the game it ran"
    ]


def test_bad_conditions_list_the_allowed_ones() -> None:
    assert problems(study_with(groups=[group(conditions=["QS", "QX", "QS", "Q"])])) == [
        "groups[0].conditions[1]: unknown condition 'QX'; allowed: 'QA', 'QR', 'QS', 'QRS'",
        "groups[0].conditions[2]: 'QS' is already listed at conditions[0]",
        "groups[0].conditions[3]: 'Q' is the baseline: participants write nothing for it, and it is "
        "evaluated beside their agents anyway (see procedures.evaluation_agents); "
        "allowed: 'QA', 'QR', 'QS', 'QRS'",
    ]
    assert problems(study_with(groups=[group(conditions=[])])) == [
        "groups[0].conditions: must name at least one condition (one per session)"
    ]


def test_an_unknown_option_lists_the_domains_options() -> None:
    assert problems(
        study_with(groups=[group(options={"builtin_shapng": True, "opponent_avoids_collisions": 1})])
    ) == [
        "groups[0].options.builtin_shapng: unknown option of soccer-v1; did you mean 'builtin_shaping'?; "
        "known options: 'builtin_shaping', 'opponent_avoids_collisions', 'random_goal_potential', "
        "'bootstrap_after_goal', 'short_batches'",
        "groups[0].options.opponent_avoids_collisions: must be true or false, not the whole number 1",
    ]


def test_options_are_checked_against_their_own_domain() -> None:
    pursuit = group(key="pursuit", domain="pursuit-v1", options={"builtin_shaping": True})
    assert problems(study_with(groups=[pursuit])) == [
        "groups[0].options.builtin_shaping: unknown option of pursuit-v1; "
        "known options: 'double_update_after_capture', 'study_timing'"
    ]


def test_tile_coding_needs_pursuit_and_qa() -> None:
    soccer = group(tile_coding=True)
    pursuit = group(key="pursuit", domain="pursuit-v1", conditions=["QR", "QS"], tile_coding=True)
    assert problems(study_with(groups=[soccer, pursuit])) == [
        "groups[0].tile_coding: soccer-v1 has no tile coding (only 'pursuit-v1' has)",
        "groups[1].tile_coding: tile coding is how participants write QA, and this group has no QA",
    ]


def test_groups_need_unique_keys_and_as_many_conditions() -> None:
    three = group(domain="pursuit-v1", conditions=["QA", "QR", "QS"])
    assert problems(study_with(groups=[group(), three, group(key="Soccer 2", weight=0)])) == [
        "groups[1].key: 'soccer' is already the key of groups[0]",
        "groups[1].conditions: has 3 condition(s) but groups[0] ('soccer') has 2: "
        "every group needs the same number, as each condition is one session",
        "groups[2].key: 'Soccer 2' is not a valid key: use lowercase letters, digits and single dashes "
        "between them, like 'exp1-soccer'",
        "groups[2].weight: must be 1 or more (not 0)",
    ]
    assert problems(study_with(groups=[])) == ["groups: the study needs at least one group ([[groups]])"]


def test_session_plan_ranges() -> None:
    assert problems(
        study_with(sessions={"time_limit_minutes": 601, "spacing_days": -1, "order": "latin"})
    ) == [
        "sessions.time_limit_minutes: must be 1 to 600 minutes, or 0 for no time limit (not 601)",
        "sessions.spacing_days: must be 0 or more days (not -1)",
        "sessions.order: must be 'permutations', 'latin_square' or 'chosen', not the text 'latin'",
    ]


def test_procedures_must_exist_in_every_groups_domain() -> None:
    pursuit = group(key="pursuit", domain="pursuit-v1")
    data = study_with(groups=[group(), pursuit], procedures={"test": "quick", "evaluation": "evaluate-exp3"})
    assert problems(data) == [
        "procedures.test: 'quick' is not a procedure of soccer-v1 (the domain of groups[0] ('soccer')); "
        "known: 'evaluate', 'evaluate-exp3', 'test'",
        "procedures.test: 'quick' is not a procedure of pursuit-v1 (the domain of groups[1] ('pursuit')); "
        "known: 'evaluate', 'evaluate-exp3', 'test'",
    ]


def test_evaluation_agents_must_be_known_and_collected() -> None:
    data = study_with(procedures={"evaluation_agents": ["QA", "QR", "QRS", "QQ", "QA"]})
    assert problems(data) == [
        "procedures.evaluation_agents: must include 'Q': every agent is judged against the baseline",
        "procedures.evaluation_agents[1]: groups[0] ('soccer') does not collect QR agents: "
        "it is not among its conditions",
        "procedures.evaluation_agents[2]: QRS agents are built from a participant's QR and QS agents "
        "(or written as QRS), and groups[0] ('soccer') collects neither QRS nor both QR and QS",
        "procedures.evaluation_agents[3]: unknown agent 'QQ'; allowed: 'Q', 'QA', 'QR', 'QS', 'QRS'",
        "procedures.evaluation_agents[4]: 'QA' is already listed at evaluation_agents[0]",
    ]


def test_an_evaluation_agent_needs_a_group_that_supplies_it() -> None:
    pursuit = group(key="pursuit", domain="pursuit-v1")
    data = study_with(groups=[group(), pursuit], procedures={"evaluation_agents": ["Q", "QR", "QRS"]})
    assert problems(data) == [
        "procedures.evaluation_agents[1]: no group collects QR agents: it is not among the conditions "
        "of groups[0] ('soccer') and groups[1] ('pursuit')",
        "procedures.evaluation_agents[2]: QRS agents are built from a participant's QR and QS agents "
        "(or written as QRS), and no group collects QRS, or both QR and QS",
    ]


def test_qrs_is_evaluated_when_the_group_collects_qr_and_qs() -> None:
    data = study_with(
        groups=[group(conditions=["QR", "QS"])], procedures={"evaluation_agents": ["Q", "QR", "QS", "QRS"]}
    )
    assert parsed(data).procedures.evaluation_agents == ["Q", "QR", "QS", "QRS"]


def test_likert_keys_are_unique_and_usable() -> None:
    item = {"key": "clarity", "text": "Clear?", "left": "No", "right": "Yes"}
    data = study_with(
        likert={"version": "", "items": [item, item, {**item, "key": "Two Words", "left": " "}]}
    )
    assert problems(data) == [
        "likert.version: must not be empty",
        "likert.items[1].key: 'clarity' is already the key of items[0]",
        "likert.items[2].key: 'Two Words' is not a valid key: use lowercase letters and digits, "
        "with single '-' or '_' between them, like 'more_time'",
        "likert.items[2].left: must not be empty",
    ]


def test_no_likert_items_is_a_study_without_the_likert_page() -> None:
    assert parsed(study_with(likert={"version": "1", "items": []})).likert.items == []


def test_demographics_must_be_known_and_asked_once() -> None:
    assert problems(study_with(demographics=["age", "sex", "age"])) == [
        "demographics[1]: unknown question 'sex'; known: 'age', 'gender', 'degree', 'major', 'rl_experience'",
        "demographics[2]: 'age' is already listed at demographics[0]",
    ]


def test_every_problem_of_a_file_is_reported_in_file_order() -> None:
    data = study_with(slug="Not A Slug", title=" ", sessions={"time_limit_minutes": -5, "pace": 1})
    data["groups"] = [group(domain="chess-v1", conditions=["QX"]), group(options={"turbo": True}, weight=0)]
    data["likert"]["items"][0].pop("right")
    found = problems(data)
    assert [problem.split(":")[0] for problem in found] == [
        "slug",
        "title",
        "sessions.time_limit_minutes",
        "sessions.pace",
        "groups[0].domain",
        "groups[0].conditions[0]",
        "groups[1].key",
        "groups[1].conditions",
        "groups[1].options.turbo",
        "groups[1].weight",
        "likert.items[0].right",
    ]


def test_the_error_text_prefixes_each_problem_with_the_source() -> None:
    with pytest.raises(StudyFileError) as caught:
        parse_study(to_toml(study_with(slug="A", title="")), "mine.toml")
    assert str(caught.value) == (
        "mine.toml: slug: 'A' is not a valid slug: use lowercase letters, digits and single dashes "
        "between them, like 'exp1-soccer'\nmine.toml: title: must not be empty"
    )
    assert caught.value.source == "mine.toml"


def test_no_message_speaks_pydantic() -> None:
    data = study_with(slug=3, sessions=[], groups=[{"weight": "x", "options": 5}], likert={"items": [7]})
    for problem in problems(data):
        assert "Input should" not in problem and "Value error" not in problem, problem


def test_a_file_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(to_toml(study_with(title="Études")).encode("latin-1"))
    with pytest.raises(StudyFileError, match="not UTF-8 text"):
        load_study_file(path)


def test_models_built_in_code_are_checked_the_same_way() -> None:
    with pytest.raises(ValidationError) as caught:
        Group(key="g", title="G", domain="soccer-v1", conditions=["QA"], options={"warp": True})
    assert caught.value.errors()[0]["loc"] == ("options", "warp")


# Properties.


@QUICK
@given(st.integers(-100, 1000))
def test_time_limits_are_0_or_1_to_600(minutes: int) -> None:
    data = study_with(sessions={"time_limit_minutes": minutes})
    if minutes == 0 or 1 <= minutes <= 600:
        assert parsed(data).sessions.time_limit_minutes == (minutes or None)
    else:
        assert problems(data) == [
            f"sessions.time_limit_minutes: must be 1 to 600 minutes, or 0 for no time limit (not {minutes})"
        ]


@QUICK
@given(st.lists(st.sampled_from(["Q", "QA", "QR", "QS", "QRS", "QZ"]), max_size=6))
def test_conditions_are_valid_exactly_when_known_distinct_and_present(conditions: list[str]) -> None:
    data = study_with(groups=[group(conditions=conditions)])
    valid = bool(conditions) and len(set(conditions)) == len(conditions) and not {"Q", "QZ"} & set(conditions)
    if valid:
        study = parsed(data)
        assert study.session_count() == len(conditions)
        assert study.procedures.evaluation_agents[0] == "Q"
        assert StudyFile.model_validate(study.as_dict()) == study
    else:
        assert all(problem.startswith("groups[0].conditions") for problem in problems(data))


@QUICK
@given(
    st.sampled_from(["", "sessions", "tlx", "consent", "procedures"]),
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=10),
)
def test_any_unknown_key_is_reported_where_it_is(table: str, key: str) -> None:
    data = base_study()
    target = data if not table else data.setdefault(table, {})
    known = set(StudyFile.model_fields) if not table else set(type(getattr(parsed(data), table)).model_fields)
    if key in known:
        return
    target[key] = 1
    place = f"{table}.{key}" if table else key
    assert [problem for problem in problems(data) if problem.startswith(f"{place}: unknown field")]


@QUICK
@given(st.dictionaries(st.sampled_from(["sessions", "tlx", "likert", "groups"]), st.integers(), max_size=4))
def test_broken_sections_never_hide_other_problems(broken: dict[str, int]) -> None:
    data = copy.deepcopy(base_study())
    data.update(broken)
    data["slug"] = "Bad Slug"
    found = problems(data)
    assert any(problem.startswith("slug: ") for problem in found)
    for section in broken:
        assert any(problem.startswith(f"{section}: ") for problem in found)
