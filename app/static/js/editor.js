/* The timed session editor: code, autosave, countdown, test runs with a live curve, replays.

   The server owns the truth (the deadline, the saved code, the runs); this page shows it and
   keeps the participant's typing safe. Anything that goes wrong is told as a plain message:
   a participant never sees a stack trace.

   This file wires the page's parts to its elements; each part is its own script, loaded
   before this one: page.js (requests, wording, the toolbar's rules), code.js (the editor),
   saver.js (autosave), countdown.js, plot.js and runs.js (test runs and their curve),
   dialogs.js (errors at a line, submitting, watching a game). */
(function () {
  "use strict";

  const shared = window.SasslabPage;
  const data = JSON.parse(document.getElementById("editor-data").textContent);
  const csrfToken = (document.querySelector('meta[name="csrf-token"]') || {}).content || "";
  const request = shared.createRequest({ csrfToken: csrfToken });
  const $ = function (id) {
    return document.getElementById(id);
  };

  const page = {
    cm: null,
    saver: null,
    plot: null,
    codeErrors: null,
    countdown: null,
    runs: null,
    submission: null,
    replay: null,
    leaving: false,
  };

  /* ---------- What the page shows ---------- */

  /** Go where the server sends us, without the unsaved-changes warning. */
  function leave(url) {
    page.leaving = true;
    window.location.assign(url);
  }

  function showNotice(text) {
    const box = $("notice");
    box.textContent = text || "";
    box.hidden = !text;
  }

  /** One line in the log; an error with a line number jumps to it when clicked. */
  function log(text, kind, error) {
    const item = document.createElement("li");
    if (kind) item.className = kind;
    const time = document.createElement("time");
    time.textContent = shared.clockTime(new Date());
    item.appendChild(time);
    if (error && error.line) {
      item.appendChild(page.codeErrors.link(text, error.line));
    } else {
      item.appendChild(document.createTextNode(text));
    }
    const list = $("run-log");
    list.appendChild(item);
    list.scrollTop = list.scrollHeight;
  }

  function setRunStatus(text) {
    const el = $("run-status");
    el.textContent = text || "";
    el.title = text || ""; // the whole line when it is cut short
  }

  function setReadOnly(on) {
    page.cm.setOption("readOnly", on);
    $("code-host").classList.toggle("readonly", Boolean(on));
  }

  function setButtons() {
    const clock = page.countdown.state();
    const finished = page.runs.lastFinished();
    const disabled = shared.toolbarState({
      timeUp: clock.timeUp,
      paused: clock.paused,
      leaving: page.leaving,
      runActive: page.runs.isActive(),
      runStarting: page.runs.isStarting(),
      replayReady: Boolean(finished && finished.replay),
    });
    $("run-button").disabled = disabled.run;
    $("cancel-button").disabled = disabled.cancel;
    $("watch-button").disabled = disabled.watch;
    $("submit-button").disabled = disabled.submit;
  }

  /* ---------- Autosave ---------- */

  function showSaveState(state) {
    const el = $("save-state");
    el.dataset.state = state.state;
    const text = window.SasslabCode.saveStateText(state, shared.clockTime);
    if (text !== null) el.textContent = text;
  }

  /** Start autosaving; a copy this browser kept that the server never got is restored first. */
  function startSaver() {
    const key = window.SasslabCode.storageKey(data.session);
    let storage = null;
    try {
      storage = window.localStorage;
    } catch (err) {
      storage = null;
    }
    const copy = window.SasslabSaver.recoverLocalCopy(storage, key, data.source, data.seq);
    page.saver = window.SasslabSaver.createSaver({
      url: data.urls.save,
      csrfToken: csrfToken,
      storageKey: key,
      initialSeq: Math.max(data.seq, copy ? copy.seq : 0),
      savedSource: data.source,
      getSource: function () {
        return page.cm.getValue();
      },
      onState: showSaveState,
      onRedirect: leave,
    });
    showSaveState(page.saver.state());
    page.cm.on("changes", function () {
      page.saver.changed();
    });
    if (copy) {
      page.cm.setValue(copy.source); // fires "changes": the copy is saved at once
      log("Restored changes this browser kept that had not reached the server.", "ok");
    }
  }

  /* ---------- The parts ---------- */

  function createCountdown() {
    return window.SasslabCountdown.createCountdown({
      deadline: data.deadline,
      paused: data.paused,
      serverNow: data.server_now,
      fetchState: function () {
        return request("GET", data.urls.state);
      },
      onRender: function (view) {
        const el = $("countdown");
        el.textContent = view.text;
        el.className = view.level ? "countdown " + view.level : "countdown";
      },
      onPauseChange: function (paused) {
        setReadOnly(paused || page.countdown.state().timeUp);
        showNotice(paused ? "The researcher has paused the timer. Editing resumes when it restarts." : "");
        setButtons();
      },
      onTimeUp: function () {
        setReadOnly(true);
        setButtons();
        showNotice("Time is up. Your last saved code is being submitted…");
        return page.saver.flush();
      },
      onExtended: function () {
        showNotice("");
        setReadOnly(page.countdown.state().paused);
        setButtons();
      },
      onSessionOver: function (redirect) {
        if (page.saver) page.saver.close();
        if (page.saver) page.saver.dropLocalCopy();
        if (redirect) leave(redirect);
      },
      isLeaving: function () {
        return page.leaving;
      },
    });
  }

  function createCurve(earlierRuns) {
    const plot = window.SasslabRuns.createCurve(
      $("plot"),
      {
        scoreLabel: data.score_label,
        lowerIsBetter: data.lower_is_better,
        baseline: data.baseline,
        earlierRuns: earlierRuns,
      },
      window.SasslabPlot
    );
    window.SasslabRuns.bindLogScale($("log-scale"), plot);
    return plot;
  }

  function createRuns() {
    return window.SasslabRuns.createRuns({
      urls: data.urls,
      scoreLabel: data.score_label,
      request: request,
      saver: page.saver,
      getSource: function () {
        return page.cm.getValue();
      },
      plot: page.plot,
      log: log,
      setStatus: setRunStatus,
      showCodeError: page.codeErrors.show,
      clearCodeError: page.codeErrors.clear,
      leave: leave,
      setButtons: setButtons,
      setRunLabel: function (text) {
        $("run-button").textContent = text;
      },
      disableCancel: function () {
        $("cancel-button").disabled = true;
      },
    });
  }

  function createSubmission() {
    return window.SasslabDialogs.createSubmitDialog({
      dialog: $("submit-dialog"),
      cancelButton: $("submit-cancel"),
      confirmButton: $("submit-confirm"),
      submitButton: $("submit-button"),
      runButton: $("run-button"),
      saver: page.saver,
      getSource: function () {
        return page.cm.getValue();
      },
      request: request,
      url: data.urls.submit,
      showNotice: showNotice,
      leave: leave,
      setButtons: setButtons,
    });
  }

  function createReplay() {
    return window.SasslabDialogs.createReplayDialog({
      dialog: $("replay-dialog"),
      host: $("replay-host"),
      closeButton: $("replay-close"),
      watchButton: $("watch-button"),
      request: request,
      urls: data.urls,
      log: log,
      setButtons: setButtons,
    });
  }

  /* ---------- Start ---------- */

  function warnBeforeLeaving(event) {
    if (page.leaving || !page.saver || !page.saver.hasUnsaved()) return undefined;
    event.preventDefault();
    event.returnValue = ""; // browsers show their own wording
    return "";
  }

  function bindButtons() {
    $("run-button").addEventListener("click", function () {
      page.runs.runTest();
    });
    $("cancel-button").addEventListener("click", function () {
      page.runs.cancel();
    });
    $("watch-button").addEventListener("click", function () {
      page.replay.watch(page.runs.lastFinished());
    });
    $("submit-button").addEventListener("click", function () {
      page.submission.ask();
    });
    window.addEventListener("beforeunload", warnBeforeLeaving);
  }

  /** Failures inside this page are reported plainly; the details go to the console only. */
  function reportPageErrors() {
    let told = false;
    window.addEventListener("error", function () {
      if (told) return;
      told = true;
      log("Something went wrong on this page. Your code is still being saved; reload if buttons stop working.", "error");
    });
    window.addEventListener("unhandledrejection", function (event) {
      event.preventDefault();
      if (window.console) console.error(event.reason);
    });
  }

  function start() {
    reportPageErrors();
    page.cm = window.SasslabCode.createEditor($("code"), data.source, window.CodeMirror);
    page.codeErrors = window.SasslabDialogs.createCodeErrors({ editor: page.cm, box: $("code-error"), document: document });
    // The countdown and the runs exist before anything asks for the buttons' state.
    page.countdown = createCountdown();
    startSaver();
    const runs = window.SasslabRuns.numberRuns(data.runs);
    page.plot = createCurve(window.SasslabRuns.finishedRuns(runs, data.active_run));
    page.runs = createRuns();
    page.submission = createSubmission();
    page.replay = createReplay();
    bindButtons();
    page.runs.restore(runs, data.active_run);
    page.countdown.start();
    setButtons();
    if (!page.cm.plain && !page.countdown.state().paused) page.cm.focus();
  }

  // Tests in a browser reach the page's state through this one name.
  window.SasslabEditor = { page: page, data: data };
  start();
})();
