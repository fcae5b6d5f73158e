// The countdown: its arithmetic and words, the clock kept in step with the server, pauses,
// extensions and the time running out, on a fake clock.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const countdownApi = require("../../app/static/js/countdown.js");
const { fakeClock } = require("./fakes.js");

const { createCountdown, formatRemaining, countdownView, clockOffset } = countdownApi;
const T0 = Date.parse("2026-12-14T10:00:00Z");
const iso = (ms) => new Date(ms).toISOString();
const MINUTE = 60 * 1000;

/**
 * A countdown on a fake clock. The server's clock is skew ms ahead of this machine's; its
 * answers to state requests come from states (a function of the server's time) or 500.
 */
function setup({ deadline = T0 + 45 * MINUTE, paused = false, skew = 0, states = null } = {}) {
  const clock = fakeClock(T0);
  const seen = { renders: [], pauses: [], timeUps: 0, extended: 0, over: [], fetches: [] };
  let leaving = false;
  const countdown = createCountdown({
    deadline: deadline === null ? null : iso(deadline),
    paused,
    serverNow: iso(T0 + skew),
    fetchState: async () => {
      seen.fetches.push(clock.now());
      if (!states) return { status: 500, body: null };
      return { status: 200, body: states(clock.now() + skew) };
    },
    onRender: (view) => seen.renders.push(view),
    onPauseChange: (p) => seen.pauses.push(p),
    onTimeUp: async () => {
      seen.timeUps += 1;
    },
    onExtended: () => (seen.extended += 1),
    onSessionOver: (redirect) => {
      seen.over.push(redirect);
      leaving = Boolean(redirect);
    },
    isLeaving: () => leaving,
    now: clock.now,
    setTimeout: clock.setTimeout,
    setInterval: clock.setInterval,
  });
  const last = () => seen.renders[seen.renders.length - 1];
  return { clock, seen, countdown, last };
}

test("time left reads mm:ss, rounded up to the second and never negative", () => {
  assert.equal(formatRemaining(45 * MINUTE), "45:00");
  assert.equal(formatRemaining(61000), "01:01");
  assert.equal(formatRemaining(200), "00:01");
  assert.equal(formatRemaining(0), "00:00");
  assert.equal(formatRemaining(-5000), "00:00");
  assert.equal(formatRemaining(125 * MINUTE), "125:00");
});

test("the countdown warns under five minutes, is urgent under one, and says when it is paused", () => {
  assert.deepEqual(countdownView(6 * MINUTE, false), { text: "06:00", level: "" });
  assert.deepEqual(countdownView(4 * MINUTE, false), { text: "04:00", level: "warn" });
  assert.deepEqual(countdownView(30000, false), { text: "00:30", level: "urgent" });
  assert.deepEqual(countdownView(30000, true), { text: "00:30 paused", level: "paused" });
  assert.deepEqual(countdownView(null, false), { text: "no limit", level: "" });
});

test("the clock offset takes the server's reading at the middle of the round trip", () => {
  assert.equal(clockOffset(iso(T0 + 5000), T0, T0 + 400), 4800);
});

test("the time left is the server's deadline against the server's clock, not this machine's", () => {
  // This machine is 2 minutes behind the server: 45 minutes by the server are 43 here.
  const { countdown, last } = setup({ skew: 2 * MINUTE });
  countdown.start();
  assert.equal(last().text, "43:00");
  assert.equal(countdown.state().offset, 2 * MINUTE);
});

test("the display is redrawn four times a second", async () => {
  const { clock, seen, countdown, last } = setup();
  countdown.start();
  await clock.advance(1000);
  assert.equal(seen.renders.length, 5);
  assert.equal(last().text, "44:59");
});

test("the deadline is read again every 30 s, and a researcher's extension shows", async () => {
  let deadline = T0 + 45 * MINUTE;
  const { clock, seen, countdown, last } = setup({
    states: (serverNow) => ({ server_now: iso(serverNow), deadline: iso(deadline), paused: false }),
  });
  countdown.start();
  await clock.advance(29999);
  assert.equal(seen.fetches.length, 0);
  deadline += 10 * MINUTE;
  await clock.advance(1);
  assert.deepEqual(seen.fetches, [T0 + 30000]);
  assert.equal(last().text, "54:30");
  await clock.advance(30000);
  assert.equal(seen.fetches.length, 2);
});

test("a failed resync keeps the last known deadline and tries again later", async () => {
  const { clock, seen, countdown, last } = setup();
  countdown.start();
  await clock.advance(60000);
  assert.equal(seen.fetches.length, 2);
  assert.equal(last().text, "44:00");
});

test("a pause freezes the time left, locks editing and resyncs every 5 s until the resume", async () => {
  // The server moves the deadline on while paused, by as long as the pause lasts.
  const deadline = T0 + 45 * MINUTE;
  let pausedSince = null;
  let pausedFor = 0;
  const { clock, seen, countdown, last } = setup({
    states: (serverNow) => ({
      server_now: iso(serverNow),
      deadline: iso(deadline + pausedFor + (pausedSince === null ? 0 : serverNow - pausedSince)),
      paused: pausedSince !== null,
    }),
  });
  countdown.start();
  await clock.advance(20000);
  pausedSince = clock.now();
  await clock.advance(10000);
  assert.deepEqual(seen.pauses, [true]);
  assert.deepEqual(last(), { text: "44:40 paused", level: "paused" });
  await clock.advance(3000);
  assert.deepEqual(last(), { text: "44:40 paused", level: "paused" }, "frozen between resyncs");
  await clock.advance(2000);
  assert.equal(seen.fetches.length, 2, "resynced 5 s after the pause was seen");
  pausedFor = clock.now() - pausedSince;
  pausedSince = null;
  await clock.advance(5000);
  assert.deepEqual(seen.pauses, [true, false]);
  assert.equal(countdown.state().paused, false);
  assert.equal(last().text, "44:35");
  await clock.advance(1000);
  assert.equal(last().text, "44:34");
  await clock.advance(29000);
  assert.equal(seen.fetches.length, 4, "back to every 30 s");
});

test("a page opened while paused shows the frozen time and says so at once", () => {
  const { seen, countdown, last } = setup({ paused: true, deadline: T0 + 10 * MINUTE });
  countdown.start();
  assert.deepEqual(seen.pauses, [true]);
  assert.deepEqual(last(), { text: "10:00 paused", level: "paused" });
});

test("time up happens once; the page then polls every 2 s until the server has submitted", async () => {
  let submitted = false;
  const deadline = T0 + 2000;
  const { clock, seen, countdown } = setup({
    deadline,
    states: (serverNow) =>
      submitted ? { status: "submitted", redirect: "/s/tlx" } : { server_now: iso(serverNow), deadline: iso(deadline), paused: false },
  });
  countdown.start();
  await clock.advance(2000);
  assert.equal(seen.timeUps, 1);
  assert.equal(countdown.state().timeUp, true);
  assert.deepEqual(seen.fetches, [T0 + 2000], "polled right after the code was saved");
  await clock.advance(2000);
  assert.deepEqual(seen.fetches, [T0 + 2000, T0 + 4000]);
  assert.equal(seen.timeUps, 1);
  submitted = true;
  await clock.advance(2000);
  assert.deepEqual(seen.over, ["/s/tlx"]);
  await clock.advance(10000);
  assert.equal(seen.fetches.length, 3, "no polling once the page is leaving");
});

test("time added after it ran out here resumes editing", async () => {
  let deadline = T0 + 1000;
  const { clock, seen, countdown, last } = setup({
    deadline,
    states: (serverNow) => ({ server_now: iso(serverNow), deadline: iso(deadline), paused: false }),
  });
  countdown.start();
  await clock.advance(1000); // its first poll still finds the time up
  assert.equal(countdown.state().timeUp, true);
  deadline = T0 + 5 * MINUTE;
  await clock.advance(2000);
  assert.equal(seen.extended, 1);
  assert.equal(countdown.state().timeUp, false);
  assert.equal(last().level, "warn");
  await clock.advance(10000);
  assert.equal(seen.fetches.length, 2, "the 2 s polling stops with the extension");
});

test("a session with no limit shows so and never runs out", async () => {
  const { clock, seen, countdown, last } = setup({ deadline: null });
  countdown.start();
  await clock.advance(60 * MINUTE);
  assert.deepEqual(last(), { text: "no limit", level: "" });
  assert.equal(countdown.remaining(), null);
  assert.equal(seen.timeUps, 0);
});

test("a session submitted elsewhere hands over to the server's next page", async () => {
  const { clock, seen, countdown } = setup({ states: () => ({ status: "submitted", redirect: "/s/tlx" }) });
  countdown.start();
  await clock.advance(30000);
  assert.deepEqual(seen.over, ["/s/tlx"]);
});
