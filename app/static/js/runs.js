/* Test runs and their curve.

   Run test saves the code, lets the server check it, then follows the run live: the run's
   event stream (status, one batch per measured point, end) extends the bold line on the
   chart, which draws new points in bursts (plot.js). A dropped stream resumes after the
   last batch; earlier runs of the session are listed in the log and stay on the chart,
   faded, beside the baseline. */
(function (root) {
  "use strict";

  const shared = root.SasslabPage || require("./page.js");
  const detailOf = (root.SasslabSaver || require("./saver.js")).detailOf;

  const RETRY_FIRST_MS = 1000; // a stream closed for good is opened again after this, doubling
  const RETRY_MAX_MS = 15000;
  const HOLD_TICK_MS = 1000; // the run button counts the seconds the server asked to wait
  const NO_RESULT = { message: "The run ended without a result." };
  const CHART_MISSING = "The chart could not be loaded; runs are still listed in the log.";

  /** How long to wait before opening a closed stream again, after attempt failures. */
  function retryDelay(attempt) {
    return Math.min(RETRY_MAX_MS, RETRY_FIRST_MS * Math.pow(2, attempt));
  }

  /** An event's JSON, or null when it is not JSON. */
  function parseEvent(event) {
    try {
      return JSON.parse(event.data);
    } catch (err) {
      return null;
    }
  }

  /** The session's runs (oldest first) with the number the participant knows them by. */
  function numberRuns(runs) {
    return (runs || []).map(function (run, i) {
      return Object.assign({}, run, { number: i + 1 });
    });
  }

  /** The runs that are over: a run still going on is drawn live from its events, not from
      the (partial) list the page was made with. */
  function finishedRuns(numbered, activeRunId) {
    return numbered.filter(function (run) {
      return run.id !== activeRunId;
    });
  }

  /** Whether a finished run has a game to watch: the server's flag where it gives one;
      otherwise a succeeded run has one. */
  function hasReplay(run) {
    return run.replay !== undefined ? Boolean(run.replay) : run.status === "succeeded";
  }

  /** An earlier run's line in the log: {text, kind, error}. */
  function earlierRunLine(run) {
    const label = "Run #" + run.number + " (earlier): " + run.status;
    if (run.error) return { text: label + " — " + shared.errorText(run.error), kind: "error", error: run.error };
    if (typeof run.average === "number") {
      const scores = ", average " + shared.formatScore(run.average) + ", asymptotic " + shared.formatScore(run.asymptotic) + ".";
      return { text: label + scores, kind: undefined, error: undefined };
    }
    return { text: label + ".", kind: undefined, error: undefined };
  }

  /** The status line while a run goes on, from its "status" event; null for other states. */
  function statusLine(number, status) {
    if (status === "queued") return "Run #" + number + ": waiting for a worker…";
    if (status === "running") return "Run #" + number + ": training…";
    return null;
  }

  function batchLine(number, batch, scoreLabel) {
    return "Run #" + number + ": " + batch.games + " games, " + scoreLabel + " " + shared.formatScore(batch.score);
  }

  /**
   * How a run's end is told: {status, log, kind, error}: the status line, the log's line and
   * its kind, and the run's error (null unless it failed).
   */
  function endReport(number, end) {
    const label = "Run #" + number;
    if (end.status === "succeeded") {
      const text = label + " finished: average " + shared.formatScore(end.average) + ", asymptotic " + shared.formatScore(end.asymptotic) + ".";
      return { status: text, log: text, kind: "ok", error: null };
    }
    if (end.status === "cancelled") {
      return { status: label + " cancelled.", log: label + " cancelled.", kind: undefined, error: null };
    }
    const error = end.error || NO_RESULT;
    const text = label + " failed: " + shared.errorText(error);
    return { status: text, log: text, kind: "error", error: error };
  }

  /**
   * Draw the chart in element (plots: plot.js's api); null, with a word in its place, when
   * the chart cannot be drawn: the editor works without it.
   * options: scoreLabel, lowerIsBetter, baseline, earlierRuns, as createPlot takes them.
   */
  function createCurve(element, options, plots) {
    let plot = null;
    try {
      plot = plots.createPlot(element, options);
    } catch (err) {
      plot = null;
      if (root.console) root.console.error(err);
    }
    if (!plot) element.textContent = CHART_MISSING;
    return plot;
  }

  /** The log scale checkbox switches the chart's y axis. */
  function bindLogScale(checkbox, plot) {
    checkbox.addEventListener("change", function () {
      if (plot) plot.setLogScale(checkbox.checked);
    });
  }

  /**
   * Create the page's runs.
   * options: urls (run, events, cancel), scoreLabel, request (page.js), saver, getSource(),
   *   plot (or null), log(text, kind, error), setStatus(text), showCodeError(error),
   *   clearCodeError(), leave(url), setButtons(), setRunLabel(text), disableCancel();
   *   for tests: EventSource, setTimeout.
   */
  function createRuns(options) {
    const EventSourceType = options.EventSource || root.EventSource;
    const setTimer = options.setTimeout || root.setTimeout.bind(root);
    const plot = options.plot || null;

    let run = null; // {id, number, source: EventSource|null, ended, points}
    let starting = false; // between the click on Run test and the server's answer
    let runCount = 0;
    let lastFinished = null; // {id, number, replay}

    function isActive() {
      return Boolean(run && !run.ended);
    }

    /** Run test: save, let the server check the code, then follow the run live. */
    function runTest() {
      if (isActive() || starting) return Promise.resolve();
      starting = true;
      options.setButtons();
      options.clearCodeError();
      options.setStatus("Checking your code…");
      return options.saver
        .flush()
        .then(function (saved) {
          if (saved.state === "closed") return null;
          if (saved.state === "error") {
            options.setStatus("");
            options.log("Not run: your code is not saved (" + saved.message + ").", "error");
            return null;
          }
          return options.request("POST", options.urls.run, { source: options.getSource(), seq: options.saver.seq() });
        })
        .then(function (answer) {
          starting = false;
          if (answer) handleRunAnswer(answer);
          options.setButtons();
        });
    }

    function handleRunAnswer(answer) {
      const body = answer.body || {};
      if (answer.status === 200 && body.run_id !== null && body.run_id !== undefined) {
        runCount += 1;
        follow(body.run_id, runCount);
        options.log("Run #" + runCount + " started.");
        return;
      }
      options.setStatus("");
      if (answer.status === 200 && body.error) {
        options.showCodeError(body.error);
        options.log("Not run: " + shared.errorText(body.error), "error", body.error);
        return;
      }
      if (answer.status === 429) {
        const wait = Math.max(1, Math.ceil(Number(body.retry_after) || 1));
        options.log("Please wait " + wait + " s before the next test run.", "error");
        holdRunButton(wait);
        return;
      }
      if (answer.status === 409 && body.redirect) {
        options.leave(body.redirect);
        return;
      }
      options.log("Not run: " + detailOf(answer) + ".", "error");
    }

    /** After a 429, the button counts down the seconds the server asked for. */
    function holdRunButton(seconds) {
      let left = seconds;
      starting = true;
      const tick = function () {
        if (left <= 0) {
          options.setRunLabel("Run test");
          starting = false;
          options.setButtons();
          return;
        }
        options.setRunLabel("Run test (wait " + left + " s)");
        left -= 1;
        setTimer(tick, HOLD_TICK_MS);
      };
      tick();
      options.setButtons();
    }

    /** Follow run runId live: its batches extend the bold curve until its end. */
    function follow(runId, number) {
      run = { id: runId, number: number, source: null, ended: false, points: 0 };
      if (plot) plot.startRun(runId, number);
      options.setStatus("Run #" + number + ": waiting for a worker…");
      connectEvents(run, 0);
      options.setButtons();
    }

    function connectEvents(followed, attempt) {
      const source = new EventSourceType(shared.urlFor(options.urls, "events", followed.id));
      followed.source = source;
      source.addEventListener("status", function (event) {
        const message = parseEvent(event);
        if (!message) return;
        const line = statusLine(followed.number, message.status);
        if (line) options.setStatus(line);
      });
      source.addEventListener("batch", function (event) {
        const batch = parseEvent(event);
        if (!batch || followed.ended) return;
        if (plot) plot.addPoint(batch);
        followed.points += 1;
        options.setStatus(batchLine(followed.number, batch, options.scoreLabel));
      });
      source.addEventListener("end", function (event) {
        source.close();
        finish(followed, parseEvent(event) || { status: "failed", error: NO_RESULT });
      });
      source.onerror = function () {
        if (followed.ended) return;
        if (source.readyState === EventSourceType.CONNECTING) {
          options.setStatus("Run #" + followed.number + ": connection lost, reconnecting…");
          return; // the browser reconnects by itself and resumes after the last batch
        }
        // Closed for good (an HTTP error): start again; batches already drawn are skipped.
        const delay = retryDelay(attempt);
        options.setStatus("Run #" + followed.number + ": connection lost, retrying in " + Math.round(delay / 1000) + " s…");
        setTimer(function () {
          if (!followed.ended) connectEvents(followed, attempt + 1);
        }, delay);
      };
    }

    function finish(ended, end) {
      ended.ended = true;
      if (plot) plot.flush();
      const report = endReport(ended.number, end);
      options.setStatus(report.status);
      options.log(report.log, report.kind, report.error || undefined);
      // Under the editor only what points into the code; a platform failure stays in the log.
      if (report.error && report.error.line) options.showCodeError(report.error);
      lastFinished = { id: ended.id, number: ended.number, replay: Boolean(end.replay) };
      options.setButtons();
    }

    /** Ask the server to cancel the run going on; its stream then ends it. */
    function cancel() {
      const cancelled = run;
      if (!cancelled || cancelled.ended) return Promise.resolve();
      options.disableCancel();
      options.setStatus("Run #" + cancelled.number + ": cancelling…");
      return options.request("POST", shared.urlFor(options.urls, "cancel", cancelled.id)).then(function (answer) {
        if (answer.status !== 200) {
          options.log("Could not cancel run #" + cancelled.number + ": " + detailOf(answer) + ".", "error");
          options.setButtons();
        }
      });
    }

    /** Earlier runs (numberRuns) in the log, the last finished one ready to watch, and the
        one still going on (activeRunId) followed again. */
    function restore(numbered, activeRunId) {
      runCount = numbered.length;
      numbered.forEach(function (earlier) {
        if (earlier.id === activeRunId) return;
        const line = earlierRunLine(earlier);
        options.log(line.text, line.kind, line.error);
      });
      if (!numbered.length && activeRunId == null) {
        options.setStatus("Run test to draw your agent's curve beside the baseline.");
      }
      const finished = finishedRuns(numbered, activeRunId);
      const last = finished[finished.length - 1];
      if (last) lastFinished = { id: last.id, number: last.number, replay: hasReplay(last) };
      if (activeRunId !== null && activeRunId !== undefined) {
        const active = numbered.find(function (earlier) {
          return earlier.id === activeRunId;
        });
        if (!active) runCount += 1;
        follow(activeRunId, active ? active.number : runCount);
        options.log("Run #" + run.number + " is still going; following it again.");
      }
    }

    return {
      runTest: runTest,
      cancel: cancel,
      follow: follow,
      restore: restore,
      isActive: isActive,
      isStarting: function () {
        return starting;
      },
      /** The run followed last: {id, number, source, ended, points}, or null. */
      current: function () {
        return run;
      },
      /** The last run that ended: {id, number, replay}, or null. */
      lastFinished: function () {
        return lastFinished;
      },
      count: function () {
        return runCount;
      },
    };
  }

  const api = {
    createRuns: createRuns,
    createCurve: createCurve,
    bindLogScale: bindLogScale,
    numberRuns: numberRuns,
    finishedRuns: finishedRuns,
    hasReplay: hasReplay,
    earlierRunLine: earlierRunLine,
    statusLine: statusLine,
    endReport: endReport,
    retryDelay: retryDelay,
    parseEvent: parseEvent,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabRuns = api;
})(typeof window !== "undefined" ? window : globalThis);
