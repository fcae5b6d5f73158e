// The code pane: soft tabs, the plain-textarea fallback, the local copy's key, the save indicator.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const { softTabWidth, insertSoftTab, createEditor, storageKey, saveStateText } = require("../../app/static/js/code.js");
const { fakeElement } = require("./fakes.js");

/** The few CodeMirror calls insertSoftTab makes, recorded. */
function fakeCodeMirror({ selected = false, ch = 0 } = {}) {
  const calls = [];
  return {
    calls,
    somethingSelected: () => selected,
    indentSelection: (how) => calls.push(["indentSelection", how]),
    getCursor: () => ({ line: 0, ch }),
    replaceSelection: (text, where, origin) => calls.push(["replaceSelection", text, where, origin]),
  };
}

test("Tab moves to the next 4-column stop, a whole stop from a stop", () => {
  assert.deepEqual([0, 1, 2, 3, 4, 5, 8].map(softTabWidth), [4, 3, 2, 1, 4, 3, 4]);
});

test("Tab inserts spaces as typing would, so undo treats it as typing", () => {
  const cm = fakeCodeMirror({ ch: 6 });
  insertSoftTab(cm);
  assert.deepEqual(cm.calls, [["replaceSelection", "  ", "end", "+input"]]);
});

test("Tab over a selection indents its lines instead of replacing them", () => {
  const cm = fakeCodeMirror({ selected: true });
  insertSoftTab(cm);
  assert.deepEqual(cm.calls, [["indentSelection", "add"]]);
});

test("without CodeMirror the textarea edits, reports changes and can be made read-only", () => {
  const textarea = fakeElement("textarea");
  const editor = createEditor(textarea, "def f():\n    pass\n", null);
  assert.equal(editor.plain, true);
  assert.equal(editor.getValue(), "def f():\n    pass\n");
  let changes = 0;
  editor.on("changes", () => changes++);
  textarea.value = "x";
  textarea.dispatch("input");
  assert.equal(changes, 1);
  assert.equal(editor.getValue(), "x");
  editor.setOption("readOnly", true);
  assert.equal(textarea.readOnly, true);
});

test("with CodeMirror the source is loaded with no undo history behind it", () => {
  const made = [];
  const CodeMirror = {
    fromTextArea: (textarea, config) => {
      const cm = { config, value: null, cleared: false };
      cm.setValue = (v) => (cm.value = v);
      cm.clearHistory = () => (cm.cleared = true);
      made.push(cm);
      return cm;
    },
  };
  const cm = createEditor(fakeElement("textarea"), "code", CodeMirror);
  assert.equal(cm.value, "code");
  assert.equal(cm.cleared, true);
  assert.equal(cm.config.indentUnit, 4);
  assert.equal(cm.config.indentWithTabs, false);
  assert.equal(cm.config.extraKeys.Tab, insertSoftTab);
  assert.deepEqual(cm.config.gutters, ["cm-error-gutter", "CodeMirror-linenumbers"]);
});

test("the local copy is kept under the session's id, or its description without one", () => {
  assert.equal(storageKey({ id: 41, number: 2, domain: "pursuit-v1", condition: "QR" }), "sasslab.editor.41");
  assert.equal(storageKey({ number: 2, domain: "pursuit-v1", condition: "QR" }), "sasslab.editor.2.pursuit-v1.QR");
});

test("the save indicator says each autosave state in words", () => {
  const at = (date) => "at " + date.toISOString();
  assert.equal(saveStateText({ state: "saved", savedAt: null }, at), "Saved");
  assert.equal(saveStateText({ state: "saved", savedAt: "2026-12-14T02:00:00Z" }, at), "Saved at 2026-12-14T02:00:00.000Z");
  assert.equal(saveStateText({ state: "pending" }, at), "Saving…");
  assert.equal(saveStateText({ state: "saving" }, at), "Saving…");
  assert.equal(saveStateText({ state: "offline" }, at), "Offline — will retry");
  assert.equal(saveStateText({ state: "error", message: "too large" }, at), "Not saved: too large");
  assert.equal(saveStateText({ state: "closed" }, at), "Submitted");
  assert.equal(saveStateText({ state: "unknown" }, at), null);
});
