// The learning curve: baseline and earlier runs drawn at once, the current run's points drawn
// together at most every 150 ms, one bold run at a time, the log axis. Plotly is a stand-in.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const { createPlot, FLUSH_MS } = require("../../app/static/js/plot.js");
const { fakeClock, fakePlotly } = require("./fakes.js");

const BASELINE = { games: [100, 200, 300], score: [40, 30, 25] };

function setup(options = {}) {
  const clock = fakeClock();
  const Plotly = fakePlotly();
  const element = {};
  const plot = createPlot(element, {
    scoreLabel: "moves to capture",
    lowerIsBetter: true,
    baseline: BASELINE,
    earlierRuns: [],
    ...options,
    Plotly,
    setTimeout: clock.setTimeout,
    clearTimeout: clock.clearTimeout,
  });
  const extends_ = () => Plotly.calls.filter((call) => call.name === "extendTraces");
  return { clock, Plotly, element, plot, extends_ };
}

const batch = (index, extra = {}) => ({ index, games: 100 * (index + 1), score: 50 - index, ...extra });

test("without Plotly there is no chart, and the editor goes on without it", () => {
  assert.equal(globalThis.Plotly, undefined);
  assert.equal(createPlot({}, { scoreLabel: "x" }), null);
});

test("the baseline is dashed, earlier runs are thin and faded, and lower-is-better is said", () => {
  const earlierRuns = [{ id: 3, number: 1, games: [100, 200], score: [60, 55] }];
  const { element } = setup({ earlierRuns });
  assert.deepEqual(element.data.map((t) => t.name), ["baseline (Q)", "run #1"]);
  assert.equal(element.data[0].line.dash, "dash");
  assert.deepEqual(element.data[0].y, [40, 30, 25]);
  assert.deepEqual(element.data[1].x, [100, 200]);
  assert.ok(element.data[1].opacity < 1 && element.data[1].line.width < 3);
  assert.equal(element.layout.annotations[0].text, "lower is better");
  assert.equal(element.layout.yaxis.title.text, "moves to capture");
});

test("no baseline, no baseline line", () => {
  const { element } = setup({ baseline: null, lowerIsBetter: false });
  assert.deepEqual(element.data, []);
  assert.deepEqual(element.layout.annotations, []);
});

test("a burst of points is drawn in one redraw, FLUSH_MS after its first point", async () => {
  const { clock, element, plot, extends_ } = setup();
  plot.startRun(9, 2);
  for (let i = 0; i < 200; i++) plot.addPoint(batch(i));
  assert.equal(extends_().length, 0, "nothing drawn per point");
  await clock.advance(FLUSH_MS - 1);
  assert.equal(extends_().length, 0);
  await clock.advance(1);
  assert.equal(extends_().length, 1);
  assert.deepEqual(extends_()[0].points, [200]);
  assert.equal(element.data[1].x.length, 200);
  assert.equal(FLUSH_MS, 150);
});

test("a steady stream of points is drawn at most every 150 ms", async () => {
  const { clock, plot, extends_ } = setup();
  plot.startRun(9, 1);
  for (let i = 0; i < 100; i++) {
    plot.addPoint(batch(i));
    await clock.advance(10); // one point every 10 ms for a second
  }
  await clock.advance(FLUSH_MS);
  const redraws = extends_().length;
  assert.ok(redraws >= 6 && redraws <= Math.ceil(1000 / FLUSH_MS) + 1, `${redraws} redraws`);
  assert.equal(plot.pointsOf(9), 100);
});

test("flush draws what has arrived at once, at a run's end", () => {
  const { plot, extends_, clock } = setup();
  plot.startRun(9, 1);
  plot.addPoint(batch(0));
  plot.addPoint(batch(1));
  plot.flush();
  assert.equal(extends_().length, 1);
  assert.equal(clock.pending().length, 0, "the pending redraw is dropped");
});

test("a batch sent twice (a reconnect) is drawn once", async () => {
  const { clock, plot } = setup();
  plot.startRun(9, 1);
  plot.addPoint(batch(0));
  plot.addPoint(batch(1));
  plot.addPoint(batch(0));
  await clock.advance(FLUSH_MS);
  assert.equal(plot.pointsOf(9), 2);
});

test("each repetition of a run is its own line, so no point is averaged away", async () => {
  const { clock, element, plot } = setup();
  plot.startRun(9, 1);
  plot.addPoint(batch(0, { repetition: 0 }));
  plot.addPoint(batch(0, { repetition: 1 }));
  plot.addPoint(batch(1, { repetition: 1 }));
  await clock.advance(FLUSH_MS);
  const runs = element.data.filter((t) => t.name === "run #1");
  assert.deepEqual(runs.map((t) => t.x.length), [1, 2]);
  assert.deepEqual(runs.map((t) => t.showlegend), [true, false]);
});

test("a new run fades the previous one: one bold line at a time", () => {
  const { element, plot, Plotly } = setup();
  plot.startRun(9, 1);
  plot.addPoint(batch(0));
  plot.startRun(10, 2);
  const restyle = Plotly.calls.find((call) => call.name === "restyle");
  assert.deepEqual(restyle.indices, [1]);
  assert.ok(restyle.style.opacity < 1);
  assert.equal(element.data[1].x.length, 1, "its points were drawn before it faded");
  assert.equal(element.data[2].line.width, 3);
});

test("following the same run again (a reload) keeps its line", () => {
  const { element, plot } = setup();
  plot.startRun(9, 1);
  plot.startRun(9, 1);
  assert.equal(element.data.filter((t) => t.name === "run #1").length, 1);
});

test("no point is drawn before a run starts", async () => {
  const { clock, plot, extends_ } = setup();
  plot.addPoint(batch(0));
  await clock.advance(FLUSH_MS);
  assert.equal(extends_().length, 0);
});

test("the log axis labels only 2 and 5 between decades; linear again when switched off", () => {
  const { plot, Plotly } = setup();
  plot.setLogScale(true);
  plot.setLogScale(false);
  const updates = Plotly.calls.filter((call) => call.name === "relayout").map((call) => call.update);
  assert.deepEqual(updates, [
    { "yaxis.type": "log", "yaxis.dtick": "D2", "yaxis.autorange": true },
    { "yaxis.type": "linear", "yaxis.dtick": null, "yaxis.autorange": true },
  ]);
});
