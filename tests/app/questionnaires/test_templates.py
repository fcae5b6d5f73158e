"""The questionnaire pages rendered: plain forms, nothing chosen by default, no TLX numbers, answers kept."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from typing import Any

import pytest
from jinja2 import ChoiceLoader, DictLoader, Environment, FileSystemLoader, StrictUndefined

from app.core.db import PROJECT_ROOT
from app.core.errors import FormErrors
from app.questionnaires import likert, service, tlx
from app.questionnaires.tlx import SCALE_KEYS, TICKS
from tests.fixtures.likert import COMPLEXITY, Item

STAND_IN_BASE = """<!DOCTYPE html><html><head><title>{% block title %}{% endblock %}</title>
{% block head %}{% endblock %}</head><body>{% block content %}{% endblock %}{% block scripts %}{% endblock %}
</body></html>"""


ITEMS = [
    # The first item's text carries markup, which the page must show as text.
    Item("useful", "The knowledge I added was <b>useful</b>.", "Not at all", "Very much"),
    COMPLEXITY,
]


class Page(HTMLParser):
    """A rendered page's inputs, forms, and the text a reader sees (not scripts, styles or attributes)."""

    def __init__(self) -> None:
        super().__init__()
        self.inputs: list[dict[str, str | None]] = []
        self.forms: list[dict[str, str | None]] = []
        self.text: list[str] = []
        self._skipping = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "input":
            self.inputs.append(dict(attrs))
        elif tag == "form":
            self.forms.append(dict(attrs))
        elif tag in ("script", "style"):
            self._skipping += 1

    def handle_endtag(self, tag: str) -> None:
        if tag in ("script", "style"):
            self._skipping -= 1

    def handle_data(self, data: str) -> None:
        if not self._skipping and data.strip():
            self.text.append(data.strip())

    def radios(self, name: str | None = None) -> list[dict[str, str | None]]:
        """The radio inputs, those of one name if given."""
        radios = [i for i in self.inputs if i.get("type") == "radio"]
        return [r for r in radios if name is None or r.get("name") == name]


@pytest.fixture(scope="module")
def env() -> Environment:
    """The project's templates, autoescaped as the app does, over a stand-in base.html if there is none."""
    project = FileSystemLoader(PROJECT_ROOT / "templates")
    loader = ChoiceLoader([project, DictLoader({"base.html": STAND_IN_BASE})])
    return Environment(loader=loader, autoescape=True, undefined=StrictUndefined)


def render(env: Environment, name: str, context: dict[str, Any]) -> tuple[str, Page]:
    """The page as HTML and parsed."""
    html = env.get_template(name).render(csrf_token="the-token", messages=[], study_title=None, **context)
    page = Page()
    page.feed(html)
    return html, page


def check_plain_post_form(page: Page) -> None:
    """One form posting to its own URL, with the CSRF token."""
    assert page.forms == [{"method": "post", "action": "", "class": page.forms[0]["class"]}]
    assert {"type": "hidden", "name": "csrf_token", "value": "the-token"} in page.inputs


@pytest.mark.parametrize("weighted", [False, True])
def test_the_tlx_has_six_lines_of_21_ticks_none_chosen(env: Environment, weighted: bool) -> None:
    _html, page = render(env, "questionnaires/tlx.html", service.tlx_context(7, weighted))
    check_plain_post_form(page)
    for key in SCALE_KEYS:
        ticks = page.radios(f"tlx_{key}")
        assert [tick["value"] for tick in ticks] == [str(t) for t in TICKS]
        assert all(tick.get("aria-label") for tick in ticks)
    pair_radios = [r for r in page.radios() if str(r["name"]).startswith("pair_")]
    assert len(pair_radios) == (30 if weighted else 0)
    assert not any("checked" in radio for radio in page.radios())


def test_the_tlx_shows_no_numbers(env: Environment) -> None:
    _html, page = render(env, "questionnaires/tlx.html", service.tlx_context(7, weighted=True))
    visible = " ".join(page.text)
    assert not re.search(r"\d", visible), visible
    assert "Mental Demand" in visible and "Very Low" in visible and "Failure" in visible
    assert "Which was the more important contributor to workload?" in visible
    assert "blank" in visible


def test_the_tlx_middle_tick_is_marked_longer(env: Environment) -> None:
    html, _page = render(env, "questionnaires/tlx.html", service.tlx_context(7, weighted=False))
    middles = re.findall(r'class="tlx-tick tlx-tick-middle">\s*<input[^>]*value="(\d+)"', html)
    assert middles == ["50"] * 6


def test_the_pairs_are_shown_in_the_sessions_order(env: Environment) -> None:
    _html, page = render(env, "questionnaires/tlx.html", service.tlx_context(12, weighted=True))
    shown = [(page.radios(f"pair_{i}")[0]["value"], page.radios(f"pair_{i}")[1]["value"]) for i in range(15)]
    assert shown == tlx.pairs_in_order(12)
    titles = [text for text in page.text if text in {scale.title for scale in tlx.SCALES}]
    assert titles[6:] == [tlx.SCALES_BY_KEY[key].title for pair in shown for key in pair]


def test_a_refused_tlx_keeps_the_answers_and_says_what_is_wrong(env: Environment) -> None:
    left = tlx.pairs_in_order(7)[3][0]
    form = {"tlx_mental": "55", "tlx_effort": "7", "pair_3": left, "pair_4": "banana"}
    with pytest.raises(FormErrors) as caught:
        tlx.parse_form(form, weighted=True, seed=7)
    context = service.tlx_context(7, True, form, caught.value.errors)
    html, page = render(env, "questionnaires/tlx.html", context)
    checked = [(r["name"], r["value"]) for r in page.radios() if "checked" in r]
    assert checked == [("tlx_mental", "55"), ("pair_3", left)]
    assert tlx.RATING_ERROR in page.text and tlx.CHOICE_ERROR in page.text
    assert 'id="tlx_effort_error"' in html and 'id="pair_4_error"' in html
    effort_group = re.search(r'<fieldset[^>]*aria-describedby="tlx_effort_question[^"]*"', html)
    assert effort_group is not None and "tlx_effort_error" in effort_group.group(0)


def test_errors_for_fields_not_on_the_page_are_shown_at_the_top(env: Environment) -> None:
    errors = {"tlx_bogus": tlx.UNKNOWN_ERROR}
    _html, page = render(env, "questionnaires/tlx.html", service.tlx_context(7, False, {}, errors))
    assert tlx.UNKNOWN_ERROR in page.text


def test_likert_items_have_ten_labelled_options_none_chosen(env: Environment) -> None:
    html, page = render(env, "questionnaires/likert.html", service.likert_context(ITEMS))
    check_plain_post_form(page)
    for item in ITEMS:
        assert [r["value"] for r in page.radios(f"likert_{item.key}")] == [str(v) for v in range(1, 11)]
        for value in range(1, 11):
            assert re.search(rf'<label class="likert-option" for="likert_{item.key}_{value}">', html)
    assert not any("checked" in radio for radio in page.radios())
    assert page.text.count("Highly complex") == 1 and "Simple" in page.text
    assert [str(v) for v in range(1, 11)] == [t for t in page.text if t.isdigit()][:10]
    assert "blank" in " ".join(page.text)


def test_likert_texts_are_escaped(env: Environment) -> None:
    html, _page = render(env, "questionnaires/likert.html", service.likert_context(ITEMS))
    assert "<b>useful</b>" not in html and "&lt;b&gt;useful&lt;/b&gt;" in html


def test_reverse_keying_is_not_shown(env: Environment) -> None:
    html, _page = render(env, "questionnaires/likert.html", service.likert_context(ITEMS))
    assert "reverse" not in html.lower()


def test_a_refused_likert_page_keeps_the_answers(env: Environment) -> None:
    form = {"likert_useful": "0", "likert_complexity": "8"}
    with pytest.raises(FormErrors) as caught:
        likert.parse_form(ITEMS, form)
    context = service.likert_context(ITEMS, form, caught.value.errors)
    _html, page = render(env, "questionnaires/likert.html", context)
    assert [(r["name"], r["value"]) for r in page.radios() if "checked" in r] == [("likert_complexity", "8")]
    assert likert.ANSWER_ERROR in page.text


def test_the_pages_static_files_exist(env: Environment) -> None:
    for name in ("questionnaires/tlx.html", "questionnaires/likert.html"):
        html, _page = render(env, name, service.tlx_context(1, True) | service.likert_context(ITEMS))
        for path in re.findall(r'(?:href|src)="/static/([^"]+)"', html):
            assert (PROJECT_ROOT / "app" / "static" / path).is_file(), path
