/* The timed session editor: code, autosave, countdown, test runs with a live curve, replays.

   The server owns the truth (the deadline, the saved code, the runs); this page shows it and
   keeps the participant's typing safe. Anything that goes wrong is told as a plain message:
   a participant never sees a stack trace. */
(function () {
  "use strict";

  const RESYNC_MS = 30000; // how often the deadline is read again (a researcher may extend it)
  const PAUSED_RESYNC_MS = 5000; // while paused, notice the resume soon
  const AFTER_DEADLINE_POLL_MS = 2000; // waiting for the server's automatic submission
  const WARN_MS = 5 * 60 * 1000;
  const URGENT_MS = 60 * 1000;
  const INDENT = 4;

  const data = JSON.parse(document.getElementById("editor-data").textContent);
  const csrfToken = (document.querySelector('meta[name="csrf-token"]') || {}).content || "";
  const $ = function (id) {
    return document.getElementById(id);
  };

  const page = {
    cm: null,
    saver: null,
    plot: null,
    clockOffset: 0, // server time minus this machine's time, in ms
    deadline: data.deadline ? Date.parse(data.deadline) : null,
    paused: Boolean(data.paused),
    pausedRemaining: null,
    deadlineReached: false,
    leaving: false,
    run: null, // {id, number, source: EventSource|null, ended, points}
    runStarting: false, // between the click on Run test and the server's answer
    replayView: null,
    runCount: 0,
    lastFinished: null, // {id, number, replay}
    errorMark: null, // {line, handle}
  };

  /* ---------- Small utilities ---------- */

  function urlFor(name, runId) {
    return data.urls[name].replace("{id}", encodeURIComponent(String(runId)));
  }

  /** A JSON request that never throws: {status, body}; status 0 means no answer at all. */
  function request(method, url, body) {
    const init = {
      method: method,
      credentials: "same-origin",
      headers: { Accept: "application/json", "X-CSRF-Token": csrfToken },
    };
    if (body !== undefined) {
      init.headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    return fetch(url, init).then(
      function (response) {
        return response.json().then(
          function (json) {
            return { status: response.status, body: json };
          },
          function () {
            return { status: response.status, body: null };
          }
        );
      },
      function () {
        return { status: 0, body: null };
      }
    );
  }

  function serverNow() {
    return Date.now() + page.clockOffset;
  }

  function clockTime(date) {
    return date.toLocaleTimeString([], { hour: "2-digit", minute: "2-digit", second: "2-digit", hour12: false });
  }

  function formatScore(x) {
    if (typeof x !== "number" || !isFinite(x)) return "—";
    return Math.abs(x) >= 1000 ? x.toFixed(0) : String(Number(x.toPrecision(3)));
  }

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
    time.textContent = clockTime(new Date());
    item.appendChild(time);
    if (error && error.line) {
      item.appendChild(errorLink(text, error.line));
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

  /* ---------- The code editor ---------- */

  /** Tab moves to the next 4-column stop with spaces; with a selection it indents the lines. */
  function insertSoftTab(cm) {
    if (cm.somethingSelected()) {
      cm.indentSelection("add");
      return;
    }
    const column = cm.getCursor().ch;
    cm.replaceSelection(" ".repeat(INDENT - (column % INDENT)), "end", "+input");
  }

  function createEditor(source) {
    const textarea = $("code");
    if (!window.CodeMirror) {
      // The library did not load: the plain textarea still edits and saves.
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
    const cm = window.CodeMirror.fromTextArea(textarea, {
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

  function setReadOnly(on) {
    page.cm.setOption("readOnly", on);
    $("code-host").classList.toggle("readonly", Boolean(on));
  }

  function clearErrorMark() {
    const mark = page.errorMark;
    if (mark && !page.cm.plain) {
      page.cm.setGutterMarker(mark.handle, "cm-error-gutter", null);
      page.cm.removeLineClass(mark.handle, "background", "cm-error-line");
    }
    page.errorMark = null;
    const box = $("code-error");
    box.hidden = true;
    box.textContent = "";
  }

  /** Put the cursor on line (1-based) and show it. */
  function jumpToLine(line) {
    const cm = page.cm;
    if (cm.plain) return;
    const index = Math.min(Math.max(line - 1, 0), cm.lineCount() - 1);
    cm.focus();
    cm.setCursor({ line: index, ch: 0 });
    cm.scrollIntoView({ line: index, ch: 0 }, 80);
  }

  function errorLink(text, line) {
    const link = document.createElement("button");
    link.type = "button";
    link.className = "code-error-link";
    link.textContent = text;
    link.title = "Go to line " + line;
    link.addEventListener("click", function () {
      jumpToLine(line);
    });
    return link;
  }

  /** The server's message is written for the participant; its kind is a code for programs. */
  function errorText(error) {
    const where = error.line ? " (line " + error.line + ")" : "";
    return (error.message || "The code could not run.") + where;
  }

  /** Show an error in the participant's code: message under the editor, marker at its line. */
  function showCodeError(error) {
    clearErrorMark();
    const box = $("code-error");
    const text = errorText(error);
    if (error.line) {
      box.appendChild(errorLink(text, error.line));
    } else {
      box.textContent = text;
    }
    box.hidden = false;
    if (!error.line || page.cm.plain) return;
    const index = Math.min(Math.max(error.line - 1, 0), page.cm.lineCount() - 1);
    const marker = document.createElement("span");
    marker.className = "cm-error-marker";
    marker.textContent = "●";
    marker.title = error.message || "error";
    marker.setAttribute("aria-label", "error on this line");
    const handle = page.cm.getLineHandle(index);
    page.cm.setGutterMarker(handle, "cm-error-gutter", marker);
    page.cm.addLineClass(handle, "background", "cm-error-line");
    page.errorMark = { line: error.line, handle: handle };
    page.cm.scrollIntoView({ line: index, ch: 0 }, 80);
  }

  /* ---------- Autosave ---------- */

  function storageKey() {
    const s = data.session;
    // A session id, where the server gives one, keeps two participants on one lab machine
    // apart; the session's own description is the fallback.
    const id = s.id !== undefined ? s.id : [s.number, s.domain, s.condition].join(".");
    return "sasslab.editor." + id;
  }

  function showSaveState(state) {
    const el = $("save-state");
    el.dataset.state = state.state;
    if (state.state === "saved") {
      el.textContent = state.savedAt ? "Saved " + clockTime(new Date(state.savedAt)) : "Saved";
    } else if (state.state === "pending" || state.state === "saving") {
      el.textContent = "Saving…";
    } else if (state.state === "offline") {
      el.textContent = "Offline — will retry";
    } else if (state.state === "error") {
      el.textContent = "Not saved: " + state.message;
    } else if (state.state === "closed") {
      el.textContent = "Submitted";
    }
  }

  /** Start autosaving; a copy this browser kept that the server never got is restored first. */
  function startSaver() {
    const key = storageKey();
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

  /* ---------- Countdown ---------- */

  function formatRemaining(ms) {
    const total = Math.max(0, Math.ceil(ms / 1000));
    const minutes = Math.floor(total / 60);
    const seconds = total % 60;
    return String(minutes).padStart(2, "0") + ":" + String(seconds).padStart(2, "0");
  }

  function remainingMs() {
    if (page.deadline === null) return null;
    if (page.paused && page.pausedRemaining !== null) return page.pausedRemaining;
    return page.deadline - serverNow();
  }

  function renderCountdown() {
    const el = $("countdown");
    const left = remainingMs();
    if (left === null) {
      el.textContent = "no limit";
      el.className = "countdown";
      return;
    }
    el.textContent = formatRemaining(left) + (page.paused ? " paused" : "");
    el.className = "countdown";
    if (page.paused) el.classList.add("paused");
    else if (left < URGENT_MS) el.classList.add("urgent");
    else if (left < WARN_MS) el.classList.add("warn");
    if (left <= 0 && !page.paused && !page.deadlineReached) deadlineReached();
  }

  /** Time is up: save what is there, then follow the server (it submits at the deadline). */
  function deadlineReached() {
    page.deadlineReached = true;
    setReadOnly(true);
    setButtons();
    showNotice("Time is up. Your last saved code is being submitted…");
    page.saver.flush().then(waitForSubmission);
  }

  function waitForSubmission() {
    if (page.leaving) return;
    syncState().then(function () {
      if (page.leaving) return;
      if (page.deadlineReached) window.setTimeout(waitForSubmission, AFTER_DEADLINE_POLL_MS);
    });
  }

  /** Apply the server's view of time: deadline, pause, and this machine's clock error. */
  function applyTiming(state, sentAt, answeredAt) {
    if (state.server_now) {
      // Half the round trip is the best guess of when the server read its clock.
      page.clockOffset = Date.parse(state.server_now) - (sentAt + answeredAt) / 2;
    }
    page.deadline = state.deadline ? Date.parse(state.deadline) : null;
    const wasPaused = page.paused;
    page.paused = Boolean(state.paused);
    page.pausedRemaining = page.paused && page.deadline !== null ? page.deadline - serverNow() : null;
    if (page.paused !== wasPaused) applyPause();
    if (page.deadlineReached && (page.deadline === null || page.deadline > serverNow())) {
      // A researcher extended the time after it ran out here: editing resumes.
      page.deadlineReached = false;
      showNotice("");
      setReadOnly(page.paused);
      setButtons();
    }
  }

  function applyPause() {
    setReadOnly(page.paused || page.deadlineReached);
    showNotice(page.paused ? "The researcher has paused the timer. Editing resumes when it restarts." : "");
    setButtons();
  }

  function syncState() {
    const sentAt = Date.now();
    return request("GET", data.urls.state).then(function (answer) {
      if (answer.status !== 200 || !answer.body) return;
      const state = answer.body;
      if (state.status === "submitted" || state.redirect) {
        if (page.saver) page.saver.close();
        if (page.saver) page.saver.dropLocalCopy();
        if (state.redirect) leave(state.redirect);
        return;
      }
      applyTiming(state, sentAt, Date.now());
      renderCountdown();
    });
  }

  function scheduleSync() {
    window.setTimeout(function () {
      syncState().then(scheduleSync);
    }, page.paused ? PAUSED_RESYNC_MS : RESYNC_MS);
  }

  function startCountdown() {
    page.clockOffset = data.server_now ? Date.parse(data.server_now) - Date.now() : 0;
    if (page.paused && page.deadline !== null) page.pausedRemaining = page.deadline - serverNow();
    if (page.paused) applyPause();
    renderCountdown();
    window.setInterval(renderCountdown, 250);
    scheduleSync();
  }

  /* ---------- Buttons ---------- */

  function runActive() {
    return Boolean(page.run && !page.run.ended);
  }

  function setButtons() {
    const locked = page.deadlineReached || page.paused || page.leaving;
    $("run-button").disabled = locked || runActive() || page.runStarting === true;
    $("cancel-button").disabled = !runActive();
    $("watch-button").disabled = !(page.lastFinished && page.lastFinished.replay);
    $("submit-button").disabled = page.deadlineReached || page.leaving;
  }

  /* ---------- Test runs ---------- */

  /** Run test: save, let the server check the code, then follow the run live. */
  function runTest() {
    if (runActive() || page.runStarting) return;
    page.runStarting = true;
    setButtons();
    clearErrorMark();
    setRunStatus("Checking your code…");
    page.saver
      .flush()
      .then(function (saved) {
        if (saved.state === "closed") return null;
        if (saved.state === "error") {
          setRunStatus("");
          log("Not run: your code is not saved (" + saved.message + ").", "error");
          return null;
        }
        const source = page.cm.getValue();
        return request("POST", data.urls.run, { source: source, seq: page.saver.seq() });
      })
      .then(function (answer) {
        page.runStarting = false;
        if (answer) handleRunAnswer(answer);
        setButtons();
      });
  }

  function handleRunAnswer(answer) {
    const body = answer.body || {};
    if (answer.status === 200 && body.run_id !== null && body.run_id !== undefined) {
      page.runCount += 1;
      followRun(body.run_id, page.runCount);
      log("Run #" + page.runCount + " started.");
      return;
    }
    setRunStatus("");
    if (answer.status === 200 && body.error) {
      showCodeError(body.error);
      log("Not run: " + errorText(body.error), "error", body.error);
      return;
    }
    if (answer.status === 429) {
      const wait = Math.max(1, Math.ceil(Number(body.retry_after) || 1));
      log("Please wait " + wait + " s before the next test run.", "error");
      holdRunButton(wait);
      return;
    }
    if (answer.status === 409 && body.redirect) {
      leave(body.redirect);
      return;
    }
    log("Not run: " + window.SasslabSaver.detailOf(answer) + ".", "error");
  }

  /** After a 429, the button counts down the seconds the server asked for. */
  function holdRunButton(seconds) {
    const button = $("run-button");
    let left = seconds;
    page.runStarting = true;
    const tick = function () {
      if (left <= 0) {
        button.textContent = "Run test";
        page.runStarting = false;
        setButtons();
        return;
      }
      button.textContent = "Run test (wait " + left + " s)";
      left -= 1;
      window.setTimeout(tick, 1000);
    };
    tick();
    setButtons();
  }

  /** Follow run id live: its batches extend the bold curve until `end`. */
  function followRun(runId, number) {
    page.run = { id: runId, number: number, source: null, ended: false, points: 0 };
    if (page.plot) page.plot.startRun(runId, number);
    setRunStatus("Run #" + number + ": waiting for a worker…");
    connectEvents(page.run, 0);
    setButtons();
  }

  function connectEvents(run, attempt) {
    const source = new EventSource(urlFor("events", run.id));
    run.source = source;
    source.addEventListener("status", function (event) {
      const message = parseEvent(event);
      if (!message) return;
      if (message.status === "queued") setRunStatus("Run #" + run.number + ": waiting for a worker…");
      if (message.status === "running") setRunStatus("Run #" + run.number + ": training…");
    });
    source.addEventListener("batch", function (event) {
      const batch = parseEvent(event);
      if (!batch || run.ended) return;
      if (page.plot) page.plot.addPoint(batch);
      run.points += 1;
      setRunStatus("Run #" + run.number + ": " + batch.games + " games, " + data.score_label + " " + formatScore(batch.score));
    });
    source.addEventListener("end", function (event) {
      source.close();
      const end = parseEvent(event) || { status: "failed", error: { message: "The run ended without a result." } };
      finishRun(run, end);
    });
    source.onerror = function () {
      if (run.ended) return;
      if (source.readyState === EventSource.CONNECTING) {
        setRunStatus("Run #" + run.number + ": connection lost, reconnecting…");
        return; // the browser reconnects by itself and resumes after the last batch
      }
      // Closed for good (an HTTP error): start again; batches already drawn are skipped.
      const delay = Math.min(15000, 1000 * Math.pow(2, attempt));
      setRunStatus("Run #" + run.number + ": connection lost, retrying in " + Math.round(delay / 1000) + " s…");
      window.setTimeout(function () {
        if (!run.ended) connectEvents(run, attempt + 1);
      }, delay);
    };
  }

  function parseEvent(event) {
    try {
      return JSON.parse(event.data);
    } catch (err) {
      return null;
    }
  }

  function finishRun(run, end) {
    run.ended = true;
    if (page.plot) page.plot.flush();
    const label = "Run #" + run.number;
    if (end.status === "succeeded") {
      const text = label + " finished: average " + formatScore(end.average) + ", asymptotic " + formatScore(end.asymptotic) + ".";
      setRunStatus(text);
      log(text, "ok");
    } else if (end.status === "cancelled") {
      setRunStatus(label + " cancelled.");
      log(label + " cancelled.");
    } else {
      const error = end.error || { message: "The run ended without a result." };
      setRunStatus(label + " failed: " + errorText(error));
      log(label + " failed: " + errorText(error), "error", error);
      // Under the editor only what points into the code; a platform failure stays in the log.
      if (error.line) showCodeError(error);
    }
    page.lastFinished = { id: run.id, number: run.number, replay: Boolean(end.replay) };
    setButtons();
  }

  function cancelRun() {
    const run = page.run;
    if (!run || run.ended) return;
    $("cancel-button").disabled = true;
    setRunStatus("Run #" + run.number + ": cancelling…");
    request("POST", urlFor("cancel", run.id)).then(function (answer) {
      if (answer.status !== 200) {
        log("Could not cancel run #" + run.number + ": " + window.SasslabSaver.detailOf(answer) + ".", "error");
        setButtons();
      }
    });
  }

  /* ---------- Watching a game ---------- */

  function openDialog(dialog) {
    if (typeof dialog.showModal === "function") dialog.showModal();
    else dialog.setAttribute("open", "");
  }

  function closeDialog(dialog) {
    if (typeof dialog.close === "function") dialog.close();
    else dialog.removeAttribute("open");
  }

  function watchGame() {
    const finished = page.lastFinished;
    if (!finished) return;
    const button = $("watch-button");
    button.disabled = true;
    request("GET", urlFor("replay", finished.id)).then(function (answer) {
      setButtons();
      if (answer.status !== 200 || !answer.body) {
        log("No game to watch for run #" + finished.number + ": " + window.SasslabSaver.detailOf(answer) + ".", "error");
        return;
      }
      const host = $("replay-host");
      host.textContent = "";
      if (!window.SasslabReplay || typeof window.SasslabReplay.mount !== "function") {
        log("The game viewer is not available on this page.", "error");
        return;
      }
      openDialog($("replay-dialog"));
      try {
        page.replayView = window.SasslabReplay.mount(host, answer.body);
      } catch (err) {
        host.textContent = "This game could not be shown.";
        if (window.console) console.error(err);
      }
    });
  }

  function closeReplay() {
    const view = page.replayView;
    page.replayView = null;
    if (view && typeof view.destroy === "function") view.destroy();
    else if (view && typeof view.unmount === "function") view.unmount();
    $("replay-host").textContent = "";
    closeDialog($("replay-dialog"));
  }

  /* ---------- Submitting ---------- */

  function askSubmit() {
    const dialog = $("submit-dialog");
    if (typeof dialog.showModal === "function") {
      dialog.showModal();
      $("submit-cancel").focus();
    } else if (window.confirm("Submit your code? You cannot change it afterwards.")) {
      submit();
    }
  }

  function submit() {
    closeDialog($("submit-dialog"));
    $("submit-button").disabled = true;
    $("run-button").disabled = true;
    showNotice("Submitting…");
    page.saver
      .flush()
      .then(function () {
        return request("POST", data.urls.submit, { source: page.cm.getValue(), seq: page.saver.seq() });
      })
      .then(function (answer) {
        const body = answer.body || {};
        if ((answer.status === 200 || answer.status === 409) && body.redirect) {
          page.saver.close();
          page.saver.dropLocalCopy();
          leave(body.redirect);
          return;
        }
        showNotice("Not submitted: " + window.SasslabSaver.detailOf(answer) + ". Your code is kept; try again.");
        setButtons();
      });
  }

  /* ---------- The curve ---------- */

  function startPlot() {
    const el = $("plot");
    // A run still going on is drawn live from its events, not from this (partial) list.
    const earlier = (data.runs || [])
      .map(function (run, i) {
        return Object.assign({}, run, { number: i + 1 });
      });
    const finished = earlier.filter(function (run) {
      return run.id !== data.active_run;
    });
    page.runCount = earlier.length;
    try {
      page.plot = window.SasslabPlot.createPlot(el, {
        scoreLabel: data.score_label,
        lowerIsBetter: data.lower_is_better,
        baseline: data.baseline,
        earlierRuns: finished,
      });
    } catch (err) {
      page.plot = null;
      if (window.console) console.error(err);
    }
    if (!page.plot) el.textContent = "The chart could not be loaded; runs are still listed in the log.";
    const logScale = $("log-scale");
    logScale.addEventListener("change", function () {
      if (page.plot) page.plot.setLogScale(logScale.checked);
    });
    return { earlier: earlier, finished: finished };
  }

  /** Earlier runs in the log, and the last finished one ready to watch. */
  function restoreRuns(runs) {
    runs.earlier.forEach(function (run) {
      if (run.id === data.active_run) return;
      const label = "Run #" + run.number + " (earlier): " + run.status;
      if (run.error) log(label + " — " + errorText(run.error), "error", run.error);
      else if (typeof run.average === "number") log(label + ", average " + formatScore(run.average) + ", asymptotic " + formatScore(run.asymptotic) + ".");
      else log(label + ".");
    });
    if (!runs.earlier.length && data.active_run == null) {
      setRunStatus("Run test to draw your agent's curve beside the baseline.");
    }
    const last = runs.finished[runs.finished.length - 1];
    if (last) {
      // The replay flag where the server gives it; otherwise a succeeded run has a game.
      const replay = last.replay !== undefined ? Boolean(last.replay) : last.status === "succeeded";
      page.lastFinished = { id: last.id, number: last.number, replay: replay };
    }
    if (data.active_run !== null && data.active_run !== undefined) {
      const active = runs.earlier.find(function (run) {
        return run.id === data.active_run;
      });
      if (!active) page.runCount += 1;
      followRun(data.active_run, active ? active.number : page.runCount);
      log("Run #" + page.run.number + " is still going; following it again.");
    }
  }

  /* ---------- Start ---------- */

  function warnBeforeLeaving(event) {
    if (page.leaving || !page.saver || !page.saver.hasUnsaved()) return undefined;
    event.preventDefault();
    event.returnValue = ""; // browsers show their own wording
    return "";
  }

  function bindButtons() {
    $("run-button").addEventListener("click", runTest);
    $("cancel-button").addEventListener("click", cancelRun);
    $("watch-button").addEventListener("click", watchGame);
    $("submit-button").addEventListener("click", askSubmit);
    $("submit-cancel").addEventListener("click", function () {
      closeDialog($("submit-dialog"));
    });
    $("submit-confirm").addEventListener("click", submit);
    $("replay-close").addEventListener("click", closeReplay);
    $("replay-dialog").addEventListener("close", function () {
      if (page.replayView || $("replay-host").firstChild) closeReplay();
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
    page.cm = createEditor(data.source);
    startSaver();
    bindButtons();
    const runs = startPlot();
    restoreRuns(runs);
    startCountdown();
    setButtons();
    if (!page.cm.plain && !page.paused) page.cm.focus();
  }

  // Tests in a browser reach the page's state through this one name.
  window.SasslabEditor = { page: page, data: data };
  start();
})();
