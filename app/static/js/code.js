/* The code pane: CodeMirror set up for Python with 4-space soft tabs (or the plain textarea
   when the library did not load), the key of the browser's local copy, and the autosave's
   state in words. */
(function (root) {
  "use strict";

  const INDENT = 4;

  /** Spaces from column to the next 4-column stop: never zero, so Tab always moves. */
  function softTabWidth(column) {
    return INDENT - (column % INDENT);
  }

  /** Tab moves to the next 4-column stop with spaces; with a selection it indents the lines. */
  function insertSoftTab(cm) {
    if (cm.somethingSelected()) {
      cm.indentSelection("add");
      return;
    }
    cm.replaceSelection(" ".repeat(softTabWidth(cm.getCursor().ch)), "end", "+input");
  }

  /** The textarea behind CodeMirror's few methods the page uses: it still edits and saves. */
  function plainEditor(textarea, source) {
    textarea.value = source;
    return {
      getValue: function () {
        return textarea.value;
      },
      setValue: function (v) {
        textarea.value = v;
      },
      on: function (name, fn) {
        if (name === "changes") textarea.addEventListener("input", fn);
      },
      setOption: function (name, value) {
        if (name === "readOnly") textarea.readOnly = Boolean(value);
      },
      plain: true,
    };
  }

  /** The editor over textarea holding source; CodeMirror is the library, or null if absent. */
  function createEditor(textarea, source, CodeMirror) {
    if (!CodeMirror) return plainEditor(textarea, source);
    const cm = CodeMirror.fromTextArea(textarea, {
      mode: { name: "python", version: 3, singleLineStringErrors: false },
      lineNumbers: true,
      indentUnit: INDENT,
      tabSize: INDENT,
      indentWithTabs: false,
      smartIndent: true,
      matchBrackets: true,
      // The template's documentation has long lines; wrapped, it reads without scrolling.
      lineWrapping: true,
      gutters: ["cm-error-gutter", "CodeMirror-linenumbers"],
      extraKeys: {
        Tab: insertSoftTab,
        "Shift-Tab": function (c) {
          c.indentSelection("subtract");
        },
        // CodeMirror keeps Tab for itself; Esc hands the keyboard back to the page.
        Esc: function (c) {
          c.getInputField().blur();
        },
      },
      viewportMargin: 50,
    });
    cm.setValue(source);
    cm.clearHistory(); // undo must not empty the editor back to the textarea's copy
    return cm;
  }

  /** Where this session's local copy is kept in the browser. */
  function storageKey(session) {
    // A session id, where the server gives one, keeps two participants on one lab machine
    // apart; the session's own description is the fallback.
    const id = session.id !== undefined ? session.id : [session.number, session.domain, session.condition].join(".");
    return "sasslab.editor." + id;
  }

  /** The save indicator's words for an autosave state; null for a state it does not show. */
  function saveStateText(state, clockTime) {
    if (state.state === "saved") return state.savedAt ? "Saved " + clockTime(new Date(state.savedAt)) : "Saved";
    if (state.state === "pending" || state.state === "saving") return "Saving…";
    if (state.state === "offline") return "Offline — will retry";
    if (state.state === "error") return "Not saved: " + state.message;
    if (state.state === "conflict") return "Not saved here: " + state.message;
    if (state.state === "closed") return "Submitted";
    return null;
  }

  const api = {
    INDENT: INDENT,
    softTabWidth: softTabWidth,
    insertSoftTab: insertSoftTab,
    createEditor: createEditor,
    storageKey: storageKey,
    saveStateText: saveStateText,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabCode = api;
})(typeof window !== "undefined" ? window : globalThis);
