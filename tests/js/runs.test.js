// Test runs: starting one, following its event stream, its end, reconnecting, cancelling,
// the server's refusals, and earlier runs brought back after a reload. The stream, the
// server, the saver and the chart are stand-ins.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const runsApi = require("../../app/static/js/runs.js");
const { fakeClock, fakeElement, fakeEventSourceClass, scriptedRequest, fakeSaver } = require("./fakes.js");

const { createRuns, createCurve, bindLogScale, numberRuns, finishedRuns, endReport, retryDelay, earlierRunLine } = runsApi;
const URLS = { run: "/api/run", events: "/api/runs/{id}/events", cancel: "/api/runs/{id}/cancel" };

/** A chart that records what it was asked to draw. */
function recordingPlot() {
  const calls = [];
  return {
    calls,
    startRun: (id, number) => calls.push(["startRun", id, number]),
    addPoint: (batch) => calls.push(["addPoint", batch.index]),
    flush: () => calls.push(["flush"]),
    setLogScale: (on) => calls.push(["setLogScale", on]),
  };
}

function setup({ script = [], saved, plot = recordingPlot() } = {}) {
  const clock = fakeClock();
  const EventSource = fakeEventSourceClass();
  const server = scriptedRequest(script);
  const saver = fakeSaver(saved);
  const ui = { logs: [], statuses: [], codeErrors: [], cleared: 0, left: [], buttons: 0, labels: [], cancelLocked: 0 };
  const runs = createRuns({
    urls: URLS,
    scoreLabel: "moves",
    request: server.request,
    saver,
    getSource: () => "def shaping(s, a, n):\n    return 0\n",
    plot,
    log: (text, kind, error) => ui.logs.push({ text, kind, error }),
    setStatus: (text) => ui.statuses.push(text),
    showCodeError: (error) => ui.codeErrors.push(error),
    clearCodeError: () => (ui.cleared += 1),
    leave: (url) => ui.left.push(url),
    setButtons: () => (ui.buttons += 1),
    setRunLabel: (text) => ui.labels.push(text),
    disableCancel: () => (ui.cancelLocked += 1),
    EventSource,
    setTimeout: clock.setTimeout,
  });
  const status = () => ui.statuses[ui.statuses.length - 1];
  const lastLog = () => ui.logs[ui.logs.length - 1];
  const stream = () => EventSource.opened[EventSource.opened.length - 1];
  return { clock, EventSource, server, saver, ui, runs, plot, status, lastLog, stream };
}

const STARTED = { status: 200, body: { run_id: 17 } };

test("Run test saves first, then sends the saved code with its seq, then follows the run", async () => {
  const { runs, saver, server, stream, plot, ui, status } = setup({ script: [STARTED] });
  const started = runs.runTest();
  assert.equal(runs.isStarting(), true);
  assert.equal(ui.cleared, 1, "the previous error is cleared");
  assert.equal(status(), "Checking your code…");
  await started;
  assert.equal(saver.flushes, 1);
  assert.deepEqual(server.requests, [{ method: "POST", url: "/api/run", body: { source: "def shaping(s, a, n):\n    return 0\n", seq: 7 } }]);
  assert.equal(runs.isStarting(), false);
  assert.equal(runs.isActive(), true);
  assert.equal(stream().url, "/api/runs/17/events");
  assert.deepEqual(plot.calls, [["startRun", 17, 1]]);
  assert.equal(status(), "Run #1: waiting for a worker…");
  assert.equal(ui.logs[0].text, "Run #1 started.");
});

test("a click while a run goes on or is starting does nothing", async () => {
  const { runs, server } = setup({ script: [STARTED] });
  const first = runs.runTest();
  runs.runTest();
  await first;
  await runs.runTest();
  assert.equal(server.requests.length, 1);
});

test("the stream's status and batches tell the run's progress and extend its line", async () => {
  const { runs, stream, plot, status } = setup({ script: [STARTED] });
  await runs.runTest();
  stream().emit("status", { status: "running" });
  assert.equal(status(), "Run #1: training…");
  stream().emit("batch", { index: 0, games: 100, score: 41.234 });
  stream().emit("batch", { index: 1, games: 200, score: 38 });
  assert.equal(status(), "Run #1: 200 games, moves 38");
  assert.equal(runs.current().points, 2);
  assert.deepEqual(plot.calls.slice(1), [["addPoint", 0], ["addPoint", 1]]);
  stream().emit("batch", "not json");
  assert.equal(runs.current().points, 2, "a damaged event is skipped");
});

test("a succeeded run draws its last points, says its scores and can be watched", async () => {
  const { runs, stream, plot, status, lastLog } = setup({ script: [STARTED] });
  await runs.runTest();
  stream().emit("end", { status: "succeeded", average: 31.52, asymptotic: 24.06, replay: true });
  assert.equal(stream().closed, true);
  assert.deepEqual(plot.calls[plot.calls.length - 1], ["flush"]);
  assert.equal(status(), "Run #1 finished: average 31.5, asymptotic 24.1.");
  assert.deepEqual(lastLog(), { text: "Run #1 finished: average 31.5, asymptotic 24.1.", kind: "ok", error: undefined });
  assert.equal(runs.isActive(), false);
  assert.deepEqual(runs.lastFinished(), { id: 17, number: 1, replay: true });
  stream().emit("batch", { index: 5, games: 600, score: 1 });
  assert.equal(runs.current().points, 0, "nothing is drawn after the end");
});

test("a run failing at a line shows the error in the code; a platform failure only in the log", async () => {
  const { runs, stream, ui, lastLog } = setup({ script: [STARTED, { status: 200, body: { run_id: 18 } }] });
  await runs.runTest();
  const error = { kind: "hook", message: "division by zero", line: 4 };
  stream().emit("end", { status: "failed", error });
  assert.deepEqual(lastLog(), { text: "Run #1 failed: division by zero (line 4)", kind: "error", error });
  assert.deepEqual(ui.codeErrors, [error]);
  await runs.runTest();
  stream().emit("end", { status: "failed", error: { kind: "internal", message: "The worker stopped." } });
  assert.equal(lastLog().text, "Run #2 failed: The worker stopped.");
  assert.equal(ui.codeErrors.length, 1);
  assert.equal(runs.lastFinished().replay, false);
});

test("an end event without a result is a failure with a plain message", async () => {
  const { runs, stream, status } = setup({ script: [STARTED] });
  await runs.runTest();
  stream().emit("end", "");
  assert.equal(status(), "Run #1 failed: The run ended without a result.");
});

test("code the server refuses to run is shown at its line and logged", async () => {
  const error = { kind: "syntax", message: "'(' was never closed", line: 2 };
  const { runs, ui, lastLog, EventSource } = setup({ script: [{ status: 200, body: { run_id: null, error } }] });
  await runs.runTest();
  assert.deepEqual(ui.codeErrors, [error]);
  assert.deepEqual(lastLog(), { text: "Not run: '(' was never closed (line 2)", kind: "error", error });
  assert.equal(EventSource.opened.length, 0);
  assert.equal(runs.isActive(), false);
});

test("code that could not be saved is not run", async () => {
  const { runs, server, lastLog } = setup({ saved: { ok: false, state: "error", seq: 7, message: "too large" } });
  await runs.runTest();
  assert.equal(server.requests.length, 0);
  assert.equal(lastLog().text, "Not run: your code is not saved (too large).");
  assert.equal(runs.isStarting(), false);
});

test("after submission (the saver closed) Run test sends nothing", async () => {
  const { runs, server, ui } = setup({ saved: { ok: false, state: "closed", seq: 7, message: "" } });
  await runs.runTest();
  assert.equal(server.requests.length, 0);
  assert.equal(ui.logs.length, 0);
});

test("too many runs: the button counts down the seconds the server asked for", async () => {
  const { runs, clock, ui, lastLog } = setup({ script: [{ status: 429, body: { retry_after: 2.5 } }] });
  await runs.runTest();
  assert.equal(lastLog().text, "Please wait 3 s before the next test run.");
  assert.deepEqual(ui.labels, ["Run test (wait 3 s)"]);
  assert.equal(runs.isStarting(), true, "the button stays locked");
  await clock.advance(2000);
  assert.deepEqual(ui.labels, ["Run test (wait 3 s)", "Run test (wait 2 s)", "Run test (wait 1 s)"]);
  await clock.advance(1000);
  assert.equal(ui.labels[ui.labels.length - 1], "Run test");
  assert.equal(runs.isStarting(), false);
});

test("a session that is over sends the participant where the server says", async () => {
  const { runs, ui } = setup({ script: [{ status: 409, body: { redirect: "/s/tlx" } }] });
  await runs.runTest();
  assert.deepEqual(ui.left, ["/s/tlx"]);
});

test("any other refusal is logged with the server's reason", async () => {
  const { runs, lastLog } = setup({ script: [{ status: 403, body: { detail: "the page is out of date" } }] });
  await runs.runTest();
  assert.deepEqual(lastLog(), { text: "Not run: the page is out of date.", kind: "error", error: undefined });
});

test("a dropped stream the browser reconnects by itself only says so", async () => {
  const { runs, stream, status, EventSource } = setup({ script: [STARTED] });
  await runs.runTest();
  stream().fail(EventSource.CONNECTING);
  assert.equal(status(), "Run #1: connection lost, reconnecting…");
  assert.equal(EventSource.opened.length, 1);
});

test("a stream closed for good is opened again, waiting longer each time", async () => {
  const { runs, stream, status, clock, EventSource } = setup({ script: [STARTED] });
  await runs.runTest();
  stream().fail(EventSource.CLOSED);
  assert.equal(status(), "Run #1: connection lost, retrying in 1 s…");
  await clock.advance(1000);
  assert.equal(EventSource.opened.length, 2);
  assert.equal(stream().url, "/api/runs/17/events");
  stream().fail(EventSource.CLOSED);
  assert.equal(status(), "Run #1: connection lost, retrying in 2 s…");
  stream().emit("end", { status: "cancelled" });
  await clock.advance(5000);
  assert.equal(EventSource.opened.length, 2, "an ended run is not followed again");
  assert.deepEqual([0, 1, 2, 3, 4, 5].map(retryDelay), [1000, 2000, 4000, 8000, 15000, 15000]);
});

test("cancel asks the server; the stream's end then ends the run", async () => {
  const { runs, stream, server, ui, status, lastLog } = setup({ script: [STARTED, { status: 200, body: {} }] });
  await runs.runTest();
  await runs.cancel();
  assert.equal(ui.cancelLocked, 1);
  assert.deepEqual(server.requests[1], { method: "POST", url: "/api/runs/17/cancel", body: undefined });
  assert.equal(status(), "Run #1: cancelling…");
  stream().emit("end", { status: "cancelled" });
  assert.equal(status(), "Run #1 cancelled.");
  assert.deepEqual(lastLog(), { text: "Run #1 cancelled.", kind: undefined, error: undefined });
});

test("a refused cancel is logged and the buttons are set again", async () => {
  const { runs, ui, lastLog } = setup({ script: [STARTED, { status: 0, body: null }] });
  await runs.runTest();
  const before = ui.buttons;
  await runs.cancel();
  assert.equal(lastLog().text, "Could not cancel run #1: the server cannot be reached.");
  assert.equal(ui.buttons, before + 1);
  assert.equal(runs.isActive(), true);
});

test("cancel without a run going on sends nothing", async () => {
  const { runs, server } = setup();
  await runs.cancel();
  assert.equal(server.requests.length, 0);
});

test("after a reload earlier runs are logged and the last finished one can be watched", () => {
  const numbered = numberRuns([
    { id: 1, status: "failed", error: { message: "bad", line: 3 } },
    { id: 2, status: "succeeded", average: 30, asymptotic: 20 },
    { id: 3, status: "cancelled" },
  ]);
  const { runs, ui, EventSource } = setup();
  runs.restore(numbered, null);
  assert.deepEqual(ui.logs.map((l) => [l.text, l.kind]), [
    ["Run #1 (earlier): failed — bad (line 3)", "error"],
    ["Run #2 (earlier): succeeded, average 30, asymptotic 20.", undefined],
    ["Run #3 (earlier): cancelled.", undefined],
  ]);
  assert.deepEqual(runs.lastFinished(), { id: 3, number: 3, replay: false });
  assert.equal(runs.count(), 3);
  assert.equal(EventSource.opened.length, 0);
});

test("after a reload the run still going on is followed again under its number", () => {
  const numbered = numberRuns([{ id: 1, status: "succeeded", replay: true }, { id: 2, status: "running" }]);
  const { runs, ui, stream, plot } = setup();
  runs.restore(numbered, 2);
  assert.equal(ui.logs.length, 2);
  assert.equal(ui.logs[1].text, "Run #2 is still going; following it again.");
  assert.equal(stream().url, "/api/runs/2/events");
  assert.deepEqual(plot.calls, [["startRun", 2, 2]]);
  assert.deepEqual(runs.lastFinished(), { id: 1, number: 1, replay: true });
});

test("an active run missing from the page's list gets the next number", () => {
  const { runs } = setup();
  runs.restore(numberRuns([{ id: 1, status: "succeeded" }]), 5);
  assert.equal(runs.current().number, 2);
  assert.equal(runs.count(), 2);
});

test("a session without runs invites the first one", () => {
  const { runs, status } = setup();
  runs.restore([], null);
  assert.equal(status(), "Run test to draw your agent's curve beside the baseline.");
  assert.equal(runs.lastFinished(), null);
});

test("runs are numbered oldest first; the active one is not among the finished", () => {
  const numbered = numberRuns([{ id: 8 }, { id: 9 }]);
  assert.deepEqual(numbered, [{ id: 8, number: 1 }, { id: 9, number: 2 }]);
  assert.deepEqual(finishedRuns(numbered, 9), [{ id: 8, number: 1 }]);
  assert.deepEqual(numberRuns(undefined), []);
});

test("an earlier run's game is watchable by the server's flag, or when it succeeded", () => {
  assert.equal(runsApi.hasReplay({ status: "succeeded" }), true);
  assert.equal(runsApi.hasReplay({ status: "succeeded", replay: false }), false);
  assert.equal(runsApi.hasReplay({ status: "failed" }), false);
  assert.equal(earlierRunLine({ number: 4, status: "queued" }).text, "Run #4 (earlier): queued.");
  assert.deepEqual(endReport(2, { status: "cancelled" }).status, "Run #2 cancelled.");
});

test("the curve is drawn with the runs that are over; without a chart a sentence stands in", () => {
  const element = fakeElement();
  let given = null;
  const plot = recordingPlot();
  assert.equal(createCurve(element, { earlierRuns: [1] }, { createPlot: (el, options) => ((given = options), plot) }), plot);
  assert.deepEqual(given, { earlierRuns: [1] });
  assert.equal(createCurve(element, {}, { createPlot: () => null }), null);
  assert.equal(element.textContent, "The chart could not be loaded; runs are still listed in the log.");
  const console_ = console.error;
  console.error = () => {};
  try {
    assert.equal(createCurve(fakeElement(), {}, undefined), null, "plot.js missing altogether");
  } finally {
    console.error = console_;
  }
});

test("the log scale box switches the chart's axis", () => {
  const box = fakeElement("input");
  const plot = recordingPlot();
  bindLogScale(box, plot);
  box.checked = true;
  box.dispatch("change");
  box.checked = false;
  box.dispatch("change");
  assert.deepEqual(plot.calls, [["setLogScale", true], ["setLogScale", false]]);
  const alone = fakeElement("input");
  bindLogScale(alone, null);
  alone.dispatch("change"); // no chart: nothing to switch, and no error
});
