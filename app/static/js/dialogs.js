/* What the editor page tells in its own boxes: an error in the participant's code shown at
   its line, the confirmation before submitting (and the submission itself), and the dialog
   that plays a test game of the trained agent. */
(function (root) {
  "use strict";

  const shared = root.SasslabPage || require("./page.js");
  const detailOf = (root.SasslabSaver || require("./saver.js")).detailOf;

  const GUTTER = "cm-error-gutter";
  const LINE_CLASS = "cm-error-line";
  const SCROLL_MARGIN = 80; // pixels kept visible around a line scrolled to
  const CONFIRM_TEXT = "Submit your code? You cannot change it afterwards.";

  /** A <dialog> shown as a modal, or merely opened where the browser has no showModal. */
  function openDialog(dialog) {
    if (typeof dialog.showModal === "function") dialog.showModal();
    else dialog.setAttribute("open", "");
  }

  function closeDialog(dialog) {
    if (typeof dialog.close === "function") dialog.close();
    else dialog.removeAttribute("open");
  }

  /** The editor's 0-based index of line (1-based), kept inside the lineCount lines. */
  function lineIndex(line, lineCount) {
    return Math.min(Math.max(line - 1, 0), lineCount - 1);
  }

  /* ---------- An error at its line ---------- */

  /**
   * Errors in the participant's code: the message under the editor, a marker in the gutter
   * and the line highlighted; a message naming a line jumps to it when clicked.
   * options: editor (CodeMirror, or code.js's plain editor), box (the element under it),
   *   document.
   */
  function createCodeErrors(options) {
    const cm = options.editor;
    const box = options.box;
    const doc = options.document || root.document;
    let mark = null; // {line, handle}

    function clear() {
      if (mark && !cm.plain) {
        cm.setGutterMarker(mark.handle, GUTTER, null);
        cm.removeLineClass(mark.handle, "background", LINE_CLASS);
      }
      mark = null;
      box.hidden = true;
      box.textContent = "";
    }

    /** Put the cursor on line (1-based) and show it. */
    function jumpTo(line) {
      if (cm.plain) return;
      const index = lineIndex(line, cm.lineCount());
      cm.focus();
      cm.setCursor({ line: index, ch: 0 });
      cm.scrollIntoView({ line: index, ch: 0 }, SCROLL_MARGIN);
    }

    /** A button reading text that jumps to line. */
    function link(text, line) {
      const button = doc.createElement("button");
      button.type = "button";
      button.className = "code-error-link";
      button.textContent = text;
      button.title = "Go to line " + line;
      button.addEventListener("click", function () {
        jumpTo(line);
      });
      return button;
    }

    function gutterMarker(error) {
      const marker = doc.createElement("span");
      marker.className = "cm-error-marker";
      marker.textContent = "●";
      marker.title = error.message || "error";
      marker.setAttribute("aria-label", "error on this line");
      return marker;
    }

    /** Show error ({message, line}) under the editor and at its line. */
    function show(error) {
      clear();
      const text = shared.errorText(error);
      if (error.line) box.appendChild(link(text, error.line));
      else box.textContent = text;
      box.hidden = false;
      if (!error.line || cm.plain) return;
      const index = lineIndex(error.line, cm.lineCount());
      const handle = cm.getLineHandle(index);
      cm.setGutterMarker(handle, GUTTER, gutterMarker(error));
      cm.addLineClass(handle, "background", LINE_CLASS);
      mark = { line: error.line, handle: handle };
      cm.scrollIntoView({ line: index, ch: 0 }, SCROLL_MARGIN);
    }

    return {
      show: show,
      clear: clear,
      jumpTo: jumpTo,
      link: link,
      /** The line marked now (1-based), or null. */
      markedLine: function () {
        return mark ? mark.line : null;
      },
    };
  }

  /* ---------- Submitting ---------- */

  /**
   * The submit confirmation and the submission.
   * options: dialog, cancelButton, confirmButton (inside it), submitButton, runButton,
   *   saver, getSource(), request (page.js), url, showNotice(text), leave(url), setButtons();
   *   for tests: confirm(text) (the browser's own question, where there is no showModal).
   */
  function createSubmitDialog(options) {
    const dialog = options.dialog;
    const confirmFn =
      options.confirm ||
      function (text) {
        return root.confirm(text);
      };

    /** Ask before submitting: the dialog where the browser has one, its own question otherwise. */
    function ask() {
      if (typeof dialog.showModal === "function") {
        dialog.showModal();
        options.cancelButton.focus(); // the safe answer has the focus
      } else if (confirmFn(CONFIRM_TEXT)) {
        return submit();
      }
      return Promise.resolve();
    }

    /** Save, submit, and go where the server sends the participant next. */
    function submit() {
      closeDialog(dialog);
      options.submitButton.disabled = true;
      options.runButton.disabled = true;
      options.showNotice("Submitting…");
      const saver = options.saver;
      return saver
        .flush()
        .then(function () {
          return options.request("POST", options.url, { source: options.getSource(), seq: saver.seq() });
        })
        .then(function (answer) {
          const body = answer.body || {};
          if ((answer.status === 200 || answer.status === 409) && body.redirect) {
            saver.close();
            saver.dropLocalCopy();
            options.leave(body.redirect);
            return;
          }
          options.showNotice("Not submitted: " + detailOf(answer) + ". Your code is kept; try again.");
          options.setButtons();
        });
    }

    options.cancelButton.addEventListener("click", function () {
      closeDialog(dialog);
    });
    options.confirmButton.addEventListener("click", submit);

    return { ask: ask, submit: submit };
  }

  /* ---------- Watching a game ---------- */

  /**
   * The dialog playing a test game of a finished run's trained agent (replay.js draws it).
   * options: dialog, host (where the player goes), closeButton, watchButton, request
   *   (page.js), urls (replay), log(text, kind), setButtons(); for tests: player (replay.js's
   *   api; read from the page at each watch otherwise).
   */
  function createReplayDialog(options) {
    const dialog = options.dialog;
    const host = options.host;
    let view = null; // the player mounted now

    function player() {
      return options.player !== undefined ? options.player : root.SasslabReplay;
    }

    /** Fetch the game of finished ({id, number}) and play it in the dialog. */
    function watch(finished) {
      if (!finished) return Promise.resolve();
      options.watchButton.disabled = true;
      return options.request("GET", shared.urlFor(options.urls, "replay", finished.id)).then(function (answer) {
        options.setButtons();
        if (answer.status !== 200 || !answer.body) {
          options.log("No game to watch for run #" + finished.number + ": " + detailOf(answer) + ".", "error");
          return;
        }
        host.textContent = "";
        const replay = player();
        if (!replay || typeof replay.mount !== "function") {
          options.log("The game viewer is not available on this page.", "error");
          return;
        }
        openDialog(dialog);
        try {
          view = replay.mount(host, answer.body);
        } catch (err) {
          host.textContent = "This game could not be shown.";
          if (root.console) root.console.error(err);
        }
      });
    }

    /** Stop the player (its timers with it) and close the dialog. */
    function close() {
      const closing = view;
      view = null;
      if (closing && typeof closing.destroy === "function") closing.destroy();
      else if (closing && typeof closing.unmount === "function") closing.unmount();
      host.textContent = "";
      closeDialog(dialog);
    }

    options.closeButton.addEventListener("click", close);
    // Esc closes a modal dialog by itself: the player must stop then too.
    dialog.addEventListener("close", function () {
      if (view || host.firstChild) close();
    });

    return {
      watch: watch,
      close: close,
      /** The player mounted now, or null. */
      view: function () {
        return view;
      },
    };
  }

  const api = {
    openDialog: openDialog,
    closeDialog: closeDialog,
    lineIndex: lineIndex,
    createCodeErrors: createCodeErrors,
    createSubmitDialog: createSubmitDialog,
    createReplayDialog: createReplayDialog,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabDialogs = api;
})(typeof window !== "undefined" ? window : globalThis);
